//! Controller tests against the mock elastic box and prescribed wall motions.

use super::*;
use crate::mock::ElasticBox;
use saxum_core::particles::flags;
use saxum_core::record::CurveRow;
use saxum_core::scene::{Axis, LoadingConfig, Rate, ServoConfig};
use saxum_core::{Boundary, ParticleSet, Side, Vec3};
use std::f64::consts::PI;

const DT: f64 = 1e-6;
const E: f64 = 10e9;
const NU: f64 = 0.25;

fn lo() -> Vec3 {
    Vec3::zeros()
}
fn hi() -> Vec3 {
    Vec3::new(0.05, 0.1, 0.05)
}

fn mock() -> ElasticBox {
    // Face mass set so that the stiffest face oscillates with ω·dt = 0.2 (period ≈ 31 steps):
    // the wall force lags the wall motion by several steps.
    let mut m = ElasticBox::new(lo(), hi(), E, NU, 3e9, 1.0, 0.1);
    let w = 0.2 / DT;
    m.face_mass = m.max_face_stiffness() / (w * w);
    m.damping = 2.0 * 0.1 * (m.max_face_stiffness() * m.face_mass).sqrt();
    m
}

/// Grid of spheres of radius `r` filling `[lo, hi]` (centres at r, 3r, ...).
fn grid(lo: Vec3, hi: Vec3, r: f64) -> ParticleSet {
    let n: Vec<usize> = (0..3)
        .map(|k| ((hi[k] - lo[k]) / (2.0 * r)).round() as usize)
        .collect();
    let mut c = Vec::new();
    for i in 0..n[0] {
        for j in 0..n[1] {
            for k in 0..n[2] {
                c.push(
                    lo + Vec3::new(
                        (2 * i + 1) as f64 * r,
                        (2 * j + 1) as f64 * r,
                        (2 * k + 1) as f64 * r,
                    ),
                );
            }
        }
    }
    let radii = vec![r; c.len()];
    ParticleSet::from_spheres(&c, &radii, 2500.0)
}

fn empty() -> ParticleSet {
    ParticleSet::default()
}

struct Run {
    c: Controller,
    b: Boundary,
    m: ElasticBox,
    t: f64,
    row: CurveRow,
}

impl Run {
    fn new(cfg: &LoadingConfig) -> Run {
        let m = mock();
        let (c, b) = Controller::new(cfg, lo(), hi(), &mut empty(), m.p_modulus()).unwrap();
        Run {
            c,
            b,
            m,
            t: 0.0,
            row: CurveRow::default(),
        }
    }
    fn step(&mut self) {
        self.c.control(&mut self.b, DT, self.t);
        self.b.advance(DT);
        self.m.step(DT, &mut self.b);
        self.t += DT;
        self.c.measure(&self.b, &mut self.row);
    }
}

fn within(x: f64, target: f64, rel: f64) -> bool {
    (x - target).abs() <= rel * target.abs()
}

#[test]
fn mock_is_stable_and_consistent() {
    let m = mock();
    assert!(DT < 0.5 * m.critical_dt());
    // Uniaxial strain ε on y only: σ_y = M·ε.
    let mut m2 = m.clone();
    m2.face[1][1] -= 1e-4;
    let s = m2.stress();
    assert!(within(s[1], m.p_modulus() * 1e-3, 1e-9));
}

#[test]
fn triaxial_servo_reaches_and_holds_confining() {
    let sc = 10e6;
    let cfg = LoadingConfig::Triaxial {
        axis: Axis::Y,
        rate: Rate::StrainRate(2.0),
        confining: sc,
        ramp_time: 2e-4,
        servo: ServoConfig::default(),
        platen_friction: 0.0,
    };
    let mut r = Run::new(&cfg);
    assert_eq!(r.c.phase(), 0);
    let mut switched_at = None;
    let mut worst_lateral = 0.0f64;
    let mut last_phase = 0;
    for n in 0..40_000 {
        let before = r.c.phase();
        let prev = r.row;
        r.step();
        let ph = r.c.phase();
        assert!(ph >= last_phase, "phases must not go back");
        last_phase = ph;
        if before == 0 && ph == 1 {
            // The switch happens in control() from the measurement of the previous step:
            // all three stresses were within tolerance for settle_steps steps.
            switched_at = Some(n);
            for i in 0..3 {
                assert!(
                    within(prev.sig[i], sc, 0.01),
                    "σ{} = {} at the switch",
                    i + 1,
                    prev.sig[i]
                );
            }
        }
        if ph == 1 {
            for i in 1..3 {
                worst_lateral = worst_lateral.max((r.row.sig[i] - sc).abs() / sc);
            }
            if r.row.eps[0] > 0.01 {
                break;
            }
        }
    }
    let n0 = switched_at.expect("consolidation never finished");
    assert!(n0 < 5_000, "consolidation took {n0} steps");
    assert!(r.row.eps[0] > 0.01, "axial loading did not reach 1% strain");
    assert!(
        worst_lateral < 0.02,
        "lateral stress strayed by {worst_lateral}"
    );
    // The axial stress rose well above the confining stress; axes and phase recorded.
    assert!(r.row.sig[0] > 5.0 * sc, "σ1 = {}", r.row.sig[0]);
    assert_eq!(r.row.axes, [1, 0, 2]);
    assert_eq!(r.row.phase, 1);
    let (s, e) = r.c.axial(&r.b);
    assert_eq!((s, e), (r.row.sig[0], r.row.eps[0]));
    // Volumetric strain is the sum.
    assert!((r.row.eps_v - r.row.eps.iter().sum::<f64>()).abs() < 1e-15);
}

#[test]
fn true_triaxial_stress_path_in_order() {
    let (s2, s3) = (30e6, 10e6);
    let cfg = LoadingConfig::TrueTriaxial {
        axis1: Axis::Y,
        axis2: Axis::Z,
        sigma2: s2,
        sigma3: s3,
        rate: Rate::Velocity(0.05),
        ramp_time: 2e-4,
        servo: ServoConfig {
            gain: 0.5,
            ..ServoConfig::default()
        },
        platen_friction: 0.2,
    };
    let mut r = Run::new(&cfg);
    assert_eq!(r.c.axes(), [1, 2, 0]);
    // Friction on the σ1 platens only.
    for w in &r.b.walls {
        assert_eq!(w.friction, if w.axis == 1 { 0.2 } else { 0.0 });
    }
    let mut stages = vec![r.c.stage()];
    let mut worst = [0.0f64; 2];
    for _ in 0..60_000 {
        let prev = r.row;
        r.step();
        let st = r.c.stage();
        if st != *stages.last().unwrap() {
            // Targets of the stage just finished, in the measurement the switch was decided on.
            let (t1, t2) = match stages.last().unwrap() {
                Stage::Consolidation => (s3, s3),
                _ => (s2, s2),
            };
            assert!(within(prev.sig[0], t1, 0.01), "σ1 {}", prev.sig[0]);
            assert!(within(prev.sig[1], t2, 0.01), "σ2 {}", prev.sig[1]);
            assert!(within(prev.sig[2], s3, 0.01), "σ3 {}", prev.sig[2]);
            stages.push(st);
        }
        if st == Stage::Axial {
            worst[0] = worst[0].max((r.row.sig[1] - s2).abs() / s2);
            worst[1] = worst[1].max((r.row.sig[2] - s3).abs() / s3);
            if r.row.eps[0] > 0.008 {
                break;
            }
        }
    }
    assert_eq!(
        stages,
        vec![Stage::Consolidation, Stage::RaiseSigma2, Stage::Axial]
    );
    assert!(r.row.eps[0] > 0.008);
    assert!(
        worst[0] < 0.02 && worst[1] < 0.02,
        "σ2, σ3 strayed by {worst:?}"
    );
    assert!(r.row.sig[0] > r.row.sig[1] && r.row.sig[1] > r.row.sig[2]);
}

#[test]
fn hydrostatic_servo_is_stable_at_full_gain() {
    for gain in [0.1, 1.0] {
        let p = 20e6;
        let cfg = LoadingConfig::Hydrostatic {
            pressure: p,
            servo: ServoConfig {
                gain,
                ..ServoConfig::default()
            },
        };
        let mut r = Run::new(&cfg);
        let mut n_settled = None;
        for n in 0..20_000 {
            r.step();
            if r.c.settled() && n_settled.is_none() {
                n_settled = Some(n);
            }
        }
        assert!(n_settled.is_some(), "gain {gain}: never settled");
        assert_eq!(r.c.phase(), 0);
        for i in 0..3 {
            assert!(
                within(r.row.sig[i], p, 0.01),
                "gain {gain}: σ = {:?}",
                r.row.sig
            );
        }
        // Equal stresses in an isotropic box: equal strains.
        let e = r.m.strain();
        assert!(within(e[0], e[1], 0.02) && within(e[2], e[1], 0.02));
    }
}

/// A ramped servo target (`servo.ramp_time`) follows the smooth ramp instead of a step:
/// much slower walls at the start, the stress near the ramp value halfway, the stage
/// completes only after the ramp, at the final target.
#[test]
fn servo_target_ramp_limits_the_wall_speed() {
    let p = 20e6;
    let ramp = 500.0 * DT;
    let run = |ramp_time: f64| {
        let cfg = LoadingConfig::Hydrostatic {
            pressure: p,
            servo: ServoConfig {
                ramp_time,
                ..ServoConfig::default()
            },
        };
        let mut r = Run::new(&cfg);
        let (mut vmax, mut half, mut settled) = (0.0f64, f64::NAN, None);
        for n in 0..5_000 {
            r.step();
            vmax = r.b.walls.iter().fold(vmax, |m, w| m.max(w.vel.abs()));
            if n == 250 {
                half = r.row.sig[1];
            }
            if r.c.settled() && settled.is_none() {
                settled = Some(n);
            }
        }
        (vmax, half, settled, r.row.sig)
    };
    let (v_step, _, s_step, _) = run(0.0);
    let (v_ramp, half, s_ramp, sig) = run(ramp);
    assert!(
        v_ramp < 0.1 * v_step,
        "ramp {v_ramp} m/s vs step {v_step} m/s"
    );
    // Halfway through the ramp the target is σ*/2 (the cosine profile's midpoint).
    assert!(within(half, 0.5 * p, 0.15), "σ at T/2 = {half}");
    let (s_step, s_ramp) = (s_step.expect("step settles"), s_ramp.expect("ramp settles"));
    assert!(
        s_ramp as f64 >= 500.0 && s_ramp > s_step,
        "{s_ramp} vs {s_step}"
    );
    for x in sig {
        assert!(within(x, p, 0.01), "{sig:?}");
    }
}

/// A stress-path stage that cannot settle within `servo.max_stage_steps` makes the
/// controller report a stall (the driver stops the run); the same test with the default
/// budget reaches axial loading.
#[test]
fn unsettled_stage_is_reported_as_stalled() {
    let cfg = |max_stage_steps: u64| LoadingConfig::Triaxial {
        axis: Axis::Y,
        rate: Rate::StrainRate(2.0),
        confining: 10e6,
        ramp_time: 0.0,
        servo: ServoConfig {
            max_stage_steps,
            ..ServoConfig::default()
        },
        platen_friction: 0.0,
    };
    // 101 steps: less than the servo needs to settle for 100 steps after reaching σ3.
    let mut r = Run::new(&cfg(101));
    let mut stalled_at = None;
    for n in 0..400 {
        r.step();
        if r.c.stalled() {
            stalled_at = Some(n);
            break;
        }
    }
    assert_eq!(stalled_at, Some(100), "stalled at {stalled_at:?}");
    assert_eq!(r.c.phase(), 0);
    let mut r = Run::new(&cfg(ServoConfig::default().max_stage_steps));
    for _ in 0..5_000 {
        r.step();
        assert!(!r.c.stalled());
    }
    assert_eq!(r.c.phase(), 1);
}

#[test]
fn servo_speed_respects_cap() {
    let cfg = LoadingConfig::Hydrostatic {
        pressure: 20e6,
        servo: ServoConfig {
            max_velocity: Some(0.01),
            ..ServoConfig::default()
        },
    };
    let mut r = Run::new(&cfg);
    for _ in 0..50 {
        r.step();
        for w in &r.b.walls {
            assert!(w.vel.abs() <= 0.01 + 1e-15);
        }
    }
    // Walls of a pair move symmetrically: inward.
    for w in &r.b.walls {
        assert!(w.sign() * w.vel > 0.0);
    }
}

#[test]
fn ramp_is_smooth_and_reaches_rate() {
    let (v, ramp) = (0.02, 1e-3);
    let cfg = LoadingConfig::Uniaxial {
        axis: Axis::Y,
        rate: Rate::Velocity(v),
        ramp_time: ramp,
        platen_friction: 0.3,
    };
    let (mut c, mut b) = Controller::new(&cfg, lo(), hi(), &mut empty(), 0.0).unwrap();
    assert_eq!(b.walls.len(), 2);
    assert!(b.walls.iter().all(|w| w.axis == 1 && w.friction == 0.3));
    assert_eq!(b.wall(1, Side::Low).unwrap().pos, 0.0);
    assert_eq!(b.wall(1, Side::High).unwrap().pos, 0.1);
    assert_eq!(c.phase(), 1);
    let max_jump = 0.5 * PI * v * DT / ramp * (1.0 + 1e-9);
    let mut prev = 0.0;
    for n in 0..1500 {
        c.control(&mut b, DT, n as f64 * DT);
        let lo_v = b.wall(1, Side::Low).unwrap().vel;
        let hi_v = b.wall(1, Side::High).unwrap().vel;
        assert_eq!(lo_v, -hi_v, "platens move symmetrically");
        if n == 0 {
            assert_eq!(lo_v, 0.0, "starts from rest");
        }
        assert!(lo_v >= prev, "monotonic");
        assert!(lo_v - prev <= max_jump, "jump {} at step {n}", lo_v - prev);
        if n >= 1000 {
            assert!((lo_v - v).abs() < 1e-15, "reaches the rate");
        }
        prev = lo_v;
    }
    // Strain rate: v = r·L0/2 per platen.
    let cfg = LoadingConfig::Uniaxial {
        axis: Axis::Y,
        rate: Rate::StrainRate(0.5),
        ramp_time: 0.0,
        platen_friction: 0.0,
    };
    let (mut c, mut b) = Controller::new(&cfg, lo(), hi(), &mut empty(), 0.0).unwrap();
    c.control(&mut b, DT, 0.0);
    assert!((b.wall(1, Side::Low).unwrap().vel - 0.025).abs() < 1e-15);
    assert!((c.platen_speed() - 0.025).abs() < 1e-15);
}

#[test]
fn triaxial_ramp_starts_at_axial_phase() {
    let cfg = LoadingConfig::Triaxial {
        axis: Axis::Y,
        rate: Rate::Velocity(0.02),
        confining: 5e6,
        ramp_time: 1e-4,
        servo: ServoConfig {
            settle_steps: 20,
            ..ServoConfig::default()
        },
        platen_friction: 0.0,
    };
    let mut r = Run::new(&cfg);
    let mut vel = Vec::new();
    while r.c.phase() == 0 {
        r.step();
        assert!(r.t < 0.01);
    }
    // The step of the switch: axial platens start from rest.
    assert_eq!(r.b.wall(1, Side::Low).unwrap().vel, 0.0);
    for _ in 0..200 {
        r.step();
        vel.push(r.b.wall(1, Side::Low).unwrap().vel);
    }
    assert!(vel.windows(2).all(|w| w[1] >= w[0]));
    assert!((vel.last().unwrap() - 0.02).abs() < 1e-15);
}

#[test]
fn measurements_match_hand_values() {
    let cfg = LoadingConfig::Triaxial {
        axis: Axis::Z,
        rate: Rate::Velocity(0.01),
        confining: 1e6,
        ramp_time: 0.0,
        servo: ServoConfig::default(),
        platen_friction: 0.0,
    };
    let (c, mut b) = Controller::new(&cfg, lo(), hi(), &mut empty(), 1e9).unwrap();
    assert_eq!(b.walls.len(), 6);
    // Prescribed wall positions: x 0.05 → 0.0502 (ε = −0.004), y 0.1 → 0.0996 (ε = 0.004),
    // z 0.05 → 0.049 (ε = 0.02).
    let set = |b: &mut Boundary, k: usize, s: Side, pos: f64, load: f64| {
        let w = b
            .walls
            .iter_mut()
            .find(|w| w.axis == k && w.side == s)
            .unwrap();
        w.pos = pos;
        w.force[k] = -w.sign() * load;
    };
    set(&mut b, 0, Side::Low, -0.0001, 1000.0);
    set(&mut b, 0, Side::High, 0.0501, 1200.0);
    set(&mut b, 1, Side::Low, 0.0002, 500.0);
    set(&mut b, 1, Side::High, 0.0998, 700.0);
    set(&mut b, 2, Side::Low, 0.0005, 9000.0);
    set(&mut b, 2, Side::High, 0.0495, 11000.0);
    let mut row = CurveRow::default();
    c.measure(&b, &mut row);
    let (lx, ly, lz) = (0.0502, 0.0996, 0.049);
    assert_eq!(row.axes, [2, 0, 1]);
    assert_eq!(row.phase, 0);
    let close = |a: f64, b: f64| (a - b).abs() <= 1e-12 * b.abs().max(1e-12);
    assert!(close(row.eps[0], 0.02), "{}", row.eps[0]);
    assert!(close(row.eps[1], -0.004), "{}", row.eps[1]);
    assert!(close(row.eps[2], 0.004), "{}", row.eps[2]);
    assert!(close(row.eps_v, 0.02));
    assert!(close(row.area[0], lx * ly));
    assert!(close(row.area[1], ly * lz));
    assert!(close(row.area[2], lx * lz));
    assert!(close(row.sig[0], 10000.0 / (lx * ly)));
    assert!(close(row.sig[1], 1100.0 / (ly * lz)));
    assert!(close(row.sig[2], 600.0 / (lx * lz)));
    assert_eq!(
        row.wall_pos,
        [-0.0001, 0.0501, 0.0002, 0.0998, 0.0005, 0.0495]
    );
    assert_eq!(
        row.wall_force,
        [1000.0, 1200.0, 500.0, 700.0, 9000.0, 11000.0]
    );
    let (s, e) = c.axial(&b);
    assert!(close(s, row.sig[0]) && close(e, 0.02));

    // Uniaxial: lateral walls absent → NaN columns, σ2 = σ3 = 0, areas from initial extents;
    // measure_particles fills the lateral strains from the displacement field.
    let cfg = LoadingConfig::Uniaxial {
        axis: Axis::Y,
        rate: Rate::Velocity(0.01),
        ramp_time: 0.0,
        platen_friction: 0.0,
    };
    let mut p = grid(lo(), hi(), 0.005);
    let (c, mut b) = Controller::new(&cfg, lo(), hi(), &mut p, 0.0).unwrap();
    set(&mut b, 1, Side::Low, 0.0005, 2500.0);
    set(&mut b, 1, Side::High, 0.0995, 2500.0);
    c.measure(&b, &mut row);
    assert_eq!(row.axes, [1, 0, 2]);
    assert_eq!(row.phase, 1);
    assert!(close(row.eps[0], 0.01));
    assert!(row.eps[1].is_nan() && row.eps[2].is_nan() && row.eps_v.is_nan());
    assert_eq!(&row.sig[1..], &[0.0, 0.0]);
    assert!(close(row.area[0], 0.05 * 0.05));
    assert!(close(row.sig[0], 2500.0 / 0.0025));
    assert!(row.wall_pos[0].is_nan() && row.wall_force[5].is_nan());
    assert_eq!(row.wall_pos[2], 0.0005);
    // Homogeneous field: ε_x = −0.003 (lateral extension), ε_z = −0.002.
    for (x, x0) in p.pos.iter_mut().zip(&p.pos0) {
        x[0] = x0[0] * 1.003 + 0.01;
        x[2] = x0[2] * 1.002;
        x[1] = x0[1] * 0.99;
    }
    c.measure_particles(&p, &mut row);
    assert!(close(row.eps[0], 0.01), "walls keep their strain");
    assert!((row.eps[1] + 0.003).abs() < 1e-12, "{}", row.eps[1]);
    assert!((row.eps[2] + 0.002).abs() < 1e-12, "{}", row.eps[2]);
    assert!((row.eps_v - 0.005).abs() < 1e-12);
}

#[test]
fn direct_tension_grips() {
    let g = 0.011;
    let cfg = LoadingConfig::DirectTension {
        axis: Axis::Y,
        rate: Rate::Velocity(0.01),
        grip: g,
        ramp_time: 0.0,
    };
    let mut p = grid(lo(), hi(), 0.005);
    p.flags[0] |= flags::GRIP_HIGH; // stale bit, must be cleared
    let (lo_b, hi_b) = p.bounds();
    let (mut c, mut b) = Controller::new(&cfg, lo_b, hi_b, &mut p, 0.0).unwrap();
    assert!(b.walls.is_empty());
    assert_eq!(b.grips.len(), 2);
    let (mut n_lo, mut n_hi) = (0, 0);
    for (x, f) in p.pos.iter().zip(&p.flags) {
        let want_lo = x[1] <= g;
        let want_hi = x[1] >= 0.1 - g;
        assert_eq!(f & flags::GRIP_LOW != 0, want_lo, "y = {}", x[1]);
        assert_eq!(f & flags::GRIP_HIGH != 0, want_hi, "y = {}", x[1]);
        n_lo += want_lo as usize;
        n_hi += want_hi as usize;
    }
    // Centres at y = 0.005 and 0.015 → one layer of 5×5 at each end.
    assert_eq!((n_lo, n_hi), (25, 25));
    c.control(&mut b, DT, 0.0);
    let lo_g = b.grips.iter().find(|g| g.flag == flags::GRIP_LOW).unwrap();
    let hi_g = b.grips.iter().find(|g| g.flag == flags::GRIP_HIGH).unwrap();
    assert_eq!(lo_g.vel, Vec3::new(0.0, -0.01, 0.0));
    assert_eq!(hi_g.vel, Vec3::new(0.0, 0.01, 0.0));
    // Pulled apart by 0.0001 + 0.0002 over the gauge length 0.1 − 2·0.011 = 0.078; the
    // specimen holds the grips with 1000 N.
    for gr in &mut b.grips {
        let s = if gr.flag == flags::GRIP_LOW {
            -1.0
        } else {
            1.0
        };
        gr.displacement = Vec3::new(0.0, s * if s < 0.0 { 0.0001 } else { 0.0002 }, 0.0);
        gr.force = Vec3::new(0.0, -s * 1000.0, 0.0);
    }
    let mut row = CurveRow::default();
    c.measure(&b, &mut row);
    let area = 0.05 * 0.05;
    assert!((row.eps[0] + 0.0003 / 0.078).abs() < 1e-15);
    assert!(
        (row.sig[0] + 1000.0 / area).abs() < 1e-9,
        "tension negative in the row"
    );
    assert!((row.area[0] - area).abs() < 1e-15);
    let (s, e) = c.axial(&b);
    assert!((s - 1000.0 / area).abs() < 1e-9 && (e - 0.0003 / 0.078).abs() < 1e-15);
    assert_eq!(c.loading_sense(), -1.0);
    assert!(c.describe().contains("negative in tension"));
    // Strain rate uses the gauge length.
    let cfg = LoadingConfig::DirectTension {
        axis: Axis::Y,
        rate: Rate::StrainRate(1.0),
        grip: g,
        ramp_time: 0.0,
    };
    let (c, _) = Controller::new(&cfg, lo_b, hi_b, &mut p, 0.0).unwrap();
    assert!((c.platen_speed() - 0.039).abs() < 1e-15);
}

#[test]
fn brazilian_disc() {
    // Disc of radius 0.025 m, axis z, thickness 0.02 m, from a fine grid.
    let mut full = grid(Vec3::zeros(), Vec3::new(0.05, 0.05, 0.02), 0.001);
    let keep: Vec<usize> = (0..full.len())
        .filter(|&i| {
            let x = full.pos[i];
            ((x[0] - 0.025).powi(2) + (x[1] - 0.025).powi(2)).sqrt() + 0.001 <= 0.025
        })
        .collect();
    let c: Vec<Vec3> = keep.iter().map(|&i| full.pos[i]).collect();
    let mut disc = ParticleSet::from_spheres(&c, &vec![0.001; c.len()], 2500.0);
    let (dl, dh) = disc.bounds();
    let cfg = LoadingConfig::Brazilian {
        axis: Axis::Y,
        rate: Rate::Velocity(0.01),
        ramp_time: 0.0,
        disc_axis: None,
        platen_friction: 0.0,
    };
    let (ctl, mut b) = Controller::new(&cfg, dl, dh, &mut disc, 0.0).unwrap();
    assert!(
        ctl.describe().contains("disc with axis z"),
        "{}",
        ctl.describe()
    );
    assert_eq!(b.walls.len(), 2);
    let p = 1000.0;
    for w in &mut b.walls {
        w.force[1] = -w.sign() * p;
    }
    let ext = dh - dl;
    let st = ctl.splitting_tensile_stress(&b).unwrap();
    assert!((st - 2.0 * p / (PI * ext[1] * ext[2])).abs() < 1e-9);
    // A box is not a disc.
    let (fl, fh) = full.bounds();
    let err = Controller::new(&cfg, fl, fh, &mut full, 0.0).unwrap_err();
    assert!(matches!(err, LoadingError::NotCylinder(_)), "{err}");
    // Disc axis given but wrong.
    let cfg_x = LoadingConfig::Brazilian {
        axis: Axis::Y,
        rate: Rate::Velocity(0.01),
        ramp_time: 0.0,
        disc_axis: Some(Axis::X),
        platen_friction: 0.0,
    };
    assert!(matches!(
        Controller::new(&cfg_x, dl, dh, &mut disc, 0.0),
        Err(LoadingError::NotCylinder(_))
    ));
}

#[test]
fn bad_configs_error() {
    let mut p = grid(lo(), hi(), 0.005);
    // Grip thicker than half the specimen.
    let dt = |grip: f64| LoadingConfig::DirectTension {
        axis: Axis::Y,
        rate: Rate::Velocity(0.01),
        grip,
        ramp_time: 0.0,
    };
    let e = Controller::new(&dt(0.06), lo(), hi(), &mut p, 0.0).unwrap_err();
    assert!(matches!(e, LoadingError::GripTooThick { grip, .. } if grip == 0.06));
    assert!(e.to_string().contains("0.06"), "{e}");
    // No particle centre in the grip layer (centres are 0.005 inside the faces).
    let e = Controller::new(&dt(0.004), lo(), hi(), &mut p, 0.0).unwrap_err();
    assert!(
        matches!(e, LoadingError::EmptyGrip { side: "low", .. }),
        "{e}"
    );
    // Config validation: gain out of range, negative confining, equal axes.
    let tri = |gain: f64, confining: f64| LoadingConfig::Triaxial {
        axis: Axis::Y,
        rate: Rate::Velocity(0.01),
        confining,
        ramp_time: 0.0,
        servo: ServoConfig {
            gain,
            ..ServoConfig::default()
        },
        platen_friction: 0.0,
    };
    let e = Controller::new(&tri(1.5, 1e6), lo(), hi(), &mut p, 1e9).unwrap_err();
    assert!(
        matches!(&e, LoadingError::Config { field, message }
            if field == "loading.Triaxial.servo.gain" && message.contains("1.5")),
        "{e}"
    );
    let e = Controller::new(&tri(0.3, -1.0), lo(), hi(), &mut p, 1e9).unwrap_err();
    assert!(matches!(&e, LoadingError::Config { field, .. } if field.ends_with("confining")));
    // Servo test without a modulus hint.
    let e = Controller::new(&tri(0.3, 1e6), lo(), hi(), &mut p, 0.0).unwrap_err();
    assert_eq!(e, LoadingError::BadModulus(0.0));
    // Degenerate bounds.
    let e = Controller::new(&tri(0.3, 1e6), lo(), lo(), &mut p, 1e9).unwrap_err();
    assert!(matches!(e, LoadingError::BadBounds { .. }));
    let tt = LoadingConfig::TrueTriaxial {
        axis1: Axis::X,
        axis2: Axis::X,
        sigma2: 2e6,
        sigma3: 1e6,
        rate: Rate::Velocity(0.01),
        ramp_time: 0.0,
        servo: ServoConfig::default(),
        platen_friction: 0.0,
    };
    assert!(Controller::new(&tt, lo(), hi(), &mut p, 1e9).is_err());
    let br = LoadingConfig::Brazilian {
        axis: Axis::Y,
        rate: Rate::Velocity(0.01),
        ramp_time: 0.0,
        disc_axis: Some(Axis::Y),
        platen_friction: 0.0,
    };
    let e = Controller::new(&br, lo(), hi(), &mut p, 0.0).unwrap_err();
    assert!(matches!(&e, LoadingError::Config { field, .. } if field.ends_with("disc_axis")));
}

#[test]
fn free_and_serde_defaults() {
    let (c, b) = Controller::new(&LoadingConfig::Free, lo(), hi(), &mut empty(), 0.0).unwrap();
    assert!(b.walls.is_empty() && b.grips.is_empty());
    assert_eq!(c.phase(), 0);
    let mut row = CurveRow::default();
    c.measure(&b, &mut row);
    assert_eq!(row.sig, [0.0; 3]);
    assert!(row.eps.iter().all(|e| e.is_nan()));
    // Old scene text (without the new fields) still parses, with the defaults.
    let cfg: LoadingConfig =
        ron::from_str("Triaxial(rate: Velocity(0.025), confining: 2e6)").unwrap();
    match cfg {
        LoadingConfig::Triaxial {
            axis,
            servo,
            platen_friction,
            ..
        } => {
            assert_eq!(axis, Axis::Y);
            assert_eq!(servo, ServoConfig::default());
            assert_eq!(servo.settle_steps, 100);
            assert_eq!(platen_friction, 0.0);
        }
        _ => unreachable!(),
    }
    let cfg: LoadingConfig = ron::from_str("Brazilian(axis: Y, rate: Velocity(0.01))").unwrap();
    assert!(matches!(
        cfg,
        LoadingConfig::Brazilian {
            disc_axis: None,
            ..
        }
    ));
}

#[test]
fn gain_beyond_the_bound_is_unstable_on_the_mock() {
    // The mock is a meaningful check of the stability bound: past α = 2 the deadbeat step
    // overshoots by more than the error and the servo diverges, where α ≤ 1 settles.
    let cfg = LoadingConfig::Hydrostatic {
        pressure: 20e6,
        servo: ServoConfig::default(),
    };
    let mut r = Run::new(&cfg);
    r.c.servo.gain = 2.5;
    let mut worst = 0.0f64;
    for _ in 0..3000 {
        r.step();
        worst = worst.max((r.row.sig[0] - 20e6).abs() / 20e6);
    }
    assert!(!r.c.settled());
    assert!(worst > 1.0, "expected divergence, worst error {worst}");
}
