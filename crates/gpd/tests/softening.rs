//! Crack-band regularisation of the linear softening law (`saxum_gpd::damage` module docs): a
//! bar pulled in direct tension dissipates the fracture energy G_f per unit cross-section at
//! every resolution, and its post-peak stress–displacement curve converges; the per-particle
//! law (one softening ratio κ for every particle size) dissipates in proportion to the
//! particle size.
mod common;
use common::*;
use saxum_core::effect::entry as ef;
use saxum_core::effects::ViscousDamping;
use saxum_core::scene::{Axis, LoadingConfig, Rate};
use saxum_core::Solver;
use saxum_gpd::config::{CriterionConfig, GpdConfig, Softening, DEFAULT_BAND_WIDTH};
use saxum_gpd::criterion::MohrCoulomb;
use saxum_gpd::damage::{CrackBand, DamageLaw, Site};

/// Young's modulus, tensile strength and fracture energies of the bar: Hillerborg's length
/// l_ch = E·G_f/σt² = 0.1 m is over twice the bar length, so the post-peak branch is stable
/// under displacement control (the bar's elastic energy at the peak, σt²·L/(2E) = 8 J/m², is
/// below G_f).
const E: f64 = 10e9;
const FT: f64 = 2e6;
const GF: f64 = 40.0;
const GC: f64 = 5000.0;
/// Bar length (m).
const L: f64 = 0.04;
/// Crack opening at which the band of the crack-band law carries no stress, 2G_f/σt (m).
const W_C: f64 = 2.0 * GF / FT;

/// The softening law of a pull.
#[derive(Clone, Copy, Debug)]
enum Law {
    /// The crack-band law with G_f, G_c and the default band width.
    Band,
    /// The per-particle law with this κ.
    PerParticle(f64),
}

/// The outcome of one pull.
struct Pull {
    /// Cell size dx (m).
    dx: f64,
    /// Energy released by damage per unit cross-section at the end (J/m²).
    fracture: f64,
    /// Peak tensile stress (Pa).
    peak: f64,
    /// Grip opening δ (m) at which the stress fell to 50 % and 20 % of the peak after it.
    d50: f64,
    d20: f64,
    /// Tensile stress at the end over the peak.
    last: f64,
    /// (δ, σ) of every step (m, Pa; tension positive).
    curve: Vec<(f64, f64)>,
    /// Mean damage of each layer along the axis.
    layers: Vec<f64>,
}

fn config(law: Law) -> GpdConfig {
    let mut cfg = elastic(E, 0.2);
    cfg.criterion = Some(CriterionConfig::MohrCoulomb {
        cohesion: 20e6,
        friction_deg: 30.0,
        tensile_strength: FT,
    });
    cfg.damage.residual = 0.0;
    cfg.damage.softening = match law {
        Law::Band => Softening::Linear {
            fracture_energy: Some(GF),
            compressive_fracture_energy: Some(GC),
            band_width: None,
            strain_ratio: None,
        },
        Law::PerParticle(k) => {
            cfg.damage.ultimate_tensile_ratio = 10.0 * k;
            Softening::Linear {
                fracture_energy: None,
                compressive_fracture_energy: None,
                band_width: None,
                strain_ratio: Some(k),
            }
        }
    };
    cfg
}

/// Pulls a bar of 2 × `len` × 2 particles (length L along y, spacing L/`len`) by grips of a
/// fifth of its length at each end (gauge 0.6 L), at 0.02 m/s each, to a grip opening of
/// 2·W_C plus the elastic stretch (the crack-band law's stress is below 5 % of the peak from
/// about 1.5 W_C on). The two middle layers are 20 % weaker, a notch as wide as the band
/// (two rows, `DEFAULT_BAND_WIDTH`; the grip junctions overstress the first free layers by
/// about 14 %), so the band forms there; the material is otherwise homogeneous. Viscous
/// damping 0.1 of the bar's first mode.
fn pull(len: usize, law: Law) -> Pull {
    let dx = L / len as f64;
    let spec = box_lattice([2, len, 2], dx, saxum_core::Vec3::zeros());
    let loading = LoadingConfig::DirectTension {
        axis: Axis::Y,
        rate: Rate::Velocity(0.02),
        grip: 0.2 * L,
        ramp_time: 2e-5,
    };
    let fx = [ef(ViscousDamping { ratio: 0.1 })];
    let mut t = Test::new(&spec, 2500.0, &config(law), &fx, &loading);
    let mid = len / 2;
    let layer = |y: f64| (y / dx) as usize;
    {
        let st = t.s.state_mut();
        for i in 0..st.particles.len() {
            let k = layer(st.particles.pos0[i].y);
            if k + 1 == mid || k == mid {
                st.props[i].strength = 0.8;
            }
        }
    }
    let gauge = 0.6 * L;
    let area = (2.0 * dx).powi(2);
    let end = 2.0 * W_C + FT / E * gauge;
    let mut curve = Vec::new();
    loop {
        t.step();
        let r = t.row();
        let delta = -r.eps[0] * gauge;
        curve.push((delta, -r.sig[0]));
        if delta >= end {
            break;
        }
    }
    let st = t.s.state();
    let mut layers = vec![0.0; len];
    for i in 0..st.particles.len() {
        layers[layer(st.particles.pos0[i].y)] += st.mat[i].d / 4.0;
    }
    let peak_at = (0..curve.len())
        .max_by(|&a, &b| curve[a].1.total_cmp(&curve[b].1))
        .unwrap();
    let peak = curve[peak_at].1;
    let after = |f: f64| {
        curve[peak_at..]
            .iter()
            .find(|c| c.1 <= f * peak)
            .map_or(f64::NAN, |c| c.0)
    };
    Pull {
        dx,
        fracture: t.s.energies().fracture / area,
        peak,
        d50: after(0.5),
        d20: after(0.2),
        last: curve.last().unwrap().1 / peak,
        curve,
        layers,
    }
}

/// The stress of `p` at grip opening `d` (linear between the steps).
fn stress_at(p: &Pull, d: f64) -> f64 {
    let c = &p.curve;
    let k = c.partition_point(|x| x.0 < d).clamp(1, c.len() - 1);
    let (a, b) = (c[k - 1], c[k]);
    if b.0 > a.0 {
        a.1 + (b.1 - a.1) * (d - a.0) / (b.0 - a.0)
    } else {
        b.1
    }
}

/// Largest difference of the post-peak curves of `a` and `b` over the peak of `b`, at grip
/// openings 0.1 W_C, 0.2 W_C, … 1.5 W_C past the elastic stretch at the peak.
fn curve_gap(a: &Pull, b: &Pull) -> f64 {
    let d0 = FT / E * 0.6 * L;
    (1..=15)
        .map(|k| {
            let d = d0 + 0.1 * k as f64 * W_C;
            (stress_at(a, d) - stress_at(b, d)).abs() / b.peak
        })
        .fold(0.0, f64::max)
}

/// Largest over smallest of `x`.
fn spread(x: &[f64]) -> f64 {
    let max = x.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let min = x.iter().copied().fold(f64::INFINITY, f64::min);
    max / min
}

/// Prints the pulls (the figures of docs/validation.md) and returns the spreads of the
/// energy per cross-section, δ50 and δ20, and the largest post-peak curve gap to the finest
/// pull.
fn report(what: &str, runs: &[Pull]) -> [f64; 4] {
    let finest = runs.last().unwrap();
    for p in runs {
        let d: Vec<String> = p.layers.iter().map(|d| format!("{d:.2}")).collect();
        println!(
            "{what}: dx = {:.1} mm: G = {:.2} J/m² = {:.3} G_f, peak {:.4} MPa, δ50 {:.2} µm, \
             δ20 {:.2} µm, end {:.3} of the peak, curve gap to the finest {:.3} of its peak\n  \
             D by layer: {}",
            p.dx * 1e3,
            p.fracture,
            p.fracture / GF,
            p.peak * 1e-6,
            p.d50 * 1e6,
            p.d20 * 1e6,
            p.last,
            curve_gap(p, finest),
            d.join(" ")
        );
    }
    let col = |f: fn(&Pull) -> f64| runs.iter().map(f).collect::<Vec<f64>>();
    let s = [
        spread(&col(|p| p.fracture)),
        spread(&col(|p| p.d50)),
        spread(&col(|p| p.d20)),
        runs.iter()
            .map(|p| curve_gap(p, finest))
            .fold(0.0, f64::max),
    ];
    println!(
        "{what}: spread (max/min) of G {:.4}, δ50 {:.4}, δ20 {:.4}; largest curve gap {:.4}",
        s[0], s[1], s[2], s[3]
    );
    s
}

/// κ of the per-particle law: the crack-band law's κ_t at dx = L/20.
fn kappa_mid() -> f64 {
    2.0 * GF * E / (FT * FT * DEFAULT_BAND_WIDTH * (L / 20.0))
}

/// The crack-band law at three resolutions (dx = L/10, L/20, L/40): the same energy per unit
/// cross-section within 10 %, G_f within 10 %, post-peak openings at 50 % and 20 % of the peak
/// within 10 %, and post-peak curves within 0.1 of the peak of the finest; the band fully
/// open (stress below 5 % of the peak). The per-particle law, with the κ that the
/// crack-band law has at dx = L/20, dissipates in proportion to dx: at L/10 and L/20 its
/// energies differ by more than 10 % (all three resolutions:
/// `tension_bar_per_particle_law_at_three_resolutions`).
#[test]
fn tension_bar_dissipates_the_fracture_energy_at_every_resolution() {
    let band: Vec<Pull> = [10, 20, 40].iter().map(|&m| pull(m, Law::Band)).collect();
    let s = report("crack band", &band);
    for p in &band {
        assert!(
            p.last < 0.05,
            "the band is not open: {} of the peak",
            p.last
        );
        assert!(
            (p.fracture / GF - 1.0).abs() < 0.1,
            "G = {} J/m² at dx = {}",
            p.fracture,
            p.dx
        );
    }
    assert!(s[0] < 1.1, "crack band: G spread {}", s[0]);
    assert!(
        s[1] < 1.1 && s[2] < 1.1,
        "crack band: δ50, δ20 spread {s:?}"
    );
    assert!(
        s[3] < 0.1,
        "crack band: post-peak curves differ by {}",
        s[3]
    );
    let k = kappa_mid();
    let old: Vec<Pull> = [10, 20]
        .iter()
        .map(|&m| pull(m, Law::PerParticle(k)))
        .collect();
    let s = report(&format!("per particle κ = {k}"), &old);
    assert!(s[0] > 1.1, "per particle: G spread {}", s[0]);
}

/// The per-particle law at the three resolutions of
/// `tension_bar_dissipates_the_fracture_energy_at_every_resolution` (the figures of
/// docs/validation.md): energy ∝ dx, spread above 10 %.
#[test]
#[ignore = "study: 25 s; run with --ignored"]
fn tension_bar_per_particle_law_at_three_resolutions() {
    let k = kappa_mid();
    let old: Vec<Pull> = [10, 20, 40]
        .iter()
        .map(|&m| pull(m, Law::PerParticle(k)))
        .collect();
    let s = report(&format!("per particle κ = {k}"), &old);
    assert!(s[0] > 1.1, "per particle: G spread {}", s[0]);
}

/// The energy one particle of cell size `cell` dissipates per unit volume, ∫ Y dD with
/// Y = σ̃²/(2E) the energy released per unit damage (uniaxial stress), driving the law along
/// the uniaxial path from 0 to `r_end` times the threshold of the branch: tension
/// (`tension`: σ̃ = −Eε on the minor principal stress) or compression (σ̃1 = Eε). Also
/// returns the strain ratio at which the particle first counts as cracked (∞: never).
fn particle_energy(law: &DamageLaw, cell: f64, tension: bool, r_end: f64) -> (f64, f64) {
    let crit = MohrCoulomb::new(20e6, 30.0, FT);
    let site = Site {
        young: E,
        strength: 1.0,
        size: cell,
    };
    let eps0 = if tension { FT / E } else { crit.sigma_c / E };
    let (mut d, mut e0, mut w, mut cracked) = (0.0, 0.0, 0.0, f64::INFINITY);
    let n = 200_000;
    for k in 1..=n {
        let r = r_end * k as f64 / n as f64;
        let eps = eps0 * r;
        let s = if tension {
            [0.0, 0.0, -E * eps]
        } else {
            [E * eps, 0.0, 0.0]
        };
        let dn = law.update(d, s, site, 0.0, &crit, &mut e0).0;
        w += (dn - d) * 0.5 * E * eps * eps;
        d = dn;
        if cracked.is_infinite() && law.cracked(d, e0, site) {
            cracked = r;
        }
    }
    (w, cracked)
}

/// One particle through the crack-band law, for cell sizes s = 0.25, 1 and 4 mm (band
/// h = 2s): h times the energy it dissipates per unit volume is G_f in tension (to full
/// damage at ε_u = 2G_f/(σt h), where it first counts as cracked) and, in uniaxial
/// compression, G_c to the end of the softening (cracked there) plus the residual plateau
/// beyond; the per-particle law dissipates one energy density at every size instead.
#[test]
fn crack_band_particle_dissipates_the_fracture_energy_over_its_band() {
    let lam = 0.2;
    let cb = CrackBand {
        tensile: GF,
        compressive: GC,
        width: DEFAULT_BAND_WIDTH,
    };
    let band = DamageLaw {
        residual: lam,
        ultimate: 5.0,
        crack_damage: 0.95,
        unilateral: true,
        softening: 1.0,
        crack_band: Some(cb),
    };
    let per = DamageLaw {
        softening: 4.0,
        crack_band: None,
        ..band
    };
    let sc = MohrCoulomb::new(20e6, 30.0, FT).sigma_c;
    for cell in [2.5e-4, 1e-3, 4e-3] {
        let h = DEFAULT_BAND_WIDTH * cell;
        let kt = cb.tensile_ratio(FT, E, cell);
        assert!((kt - 2.0 * GF * E / (FT * FT * h)).abs() < 1e-9 * kt);
        let (w, at) = particle_energy(&band, cell, true, 1.01 * kt);
        assert!(
            (h * w / GF - 1.0).abs() < 1e-3,
            "tension, s = {cell}: {} J/m²",
            h * w
        );
        assert!(
            (at / kt - 1.0).abs() < 1e-3,
            "tension cracked at r = {at}, κ_t = {kt}"
        );
        // Compression to 1.5 κ: G_c to the end of the softening (r = κ), then the residual
        // plateau D = 1 − λ/r, which dissipates ½Eε0²·λ·(r − κ) per unit volume.
        let kc = cb.shear_ratio(lam, E, sc / E, cell);
        let (w, at) = particle_energy(&band, cell, false, 1.5 * kc);
        let want = GC + h * 0.5 * sc * sc / E * lam * 0.5 * kc;
        assert!(
            (h * w / want - 1.0).abs() < 1e-3,
            "compression, s = {cell}: {} vs {want} J/m²",
            h * w
        );
        assert!(
            (at / kc - 1.0).abs() < 1e-3,
            "compression cracked at r = {at}, κ_c = {kc}"
        );
        // The per-particle law: one energy density (to full damage at η = 5) at every size.
        let (w, _) = particle_energy(&per, cell, true, 6.0);
        let want = FT * FT / E * (0.5 + (1.0 + lam) * 3.0 / 2.0 + lam * 1.0);
        assert!(
            (w / want - 1.0).abs() < 1e-3,
            "per particle, s = {cell}: {w} J/m³"
        );
    }
}
