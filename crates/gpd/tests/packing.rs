//! GPD on irregular particle sets (compacted random packings from the project's packer):
//! volumes shared in proportion to r³, per-particle smoothing lengths, symmetric h_ij, the
//! automatic kernel correction and the `Consistent` momentum form (`saxum_gpd::solver`
//! setup, `GpdConfig::momentum`). Verification on an 8,000-sphere packing (radius ratio
//! 1.5): a linear velocity field gives a uniform strain rate; the P-wave speed with both
//! momentum forms; the homogeneous cube's uniaxial and true-triaxial peaks against its
//! strength criterion on a 1,000-sphere packing (default suite) and on the 8,000-sphere one
//! (`#[ignore]`: minutes); the residual of the `Consistent` form following the deformation.
mod common;
use common::*;
use saxum_core::effect::{entry as ef, NONE};
use saxum_core::effects::ViscousDamping;
use saxum_core::scene::{Axis, LoadingConfig, Rate, ServoConfig};
use saxum_core::specimen::Specimen;
use saxum_core::{Boundary, Mat3, Solver};
use saxum_gpd::config::{CriterionConfig, GpdConfig, MomentumForm};
use saxum_gpd::effects::{ArtificialViscosity, KernelCorrection};
use saxum_gpd::GpdSolver;
use std::sync::OnceLock;

/// The 8,000-sphere packing of a 0.1 m cube (radius ratio 1.5, seed 11), generated once for
/// the tests of this file.
fn cube_8000() -> &'static Specimen {
    static P: OnceLock<Specimen> = OnceLock::new();
    P.get_or_init(|| packing([0.1, 0.1, 0.1], 8000, 1.5, 11))
}

/// One step of a linear velocity field v = A·x on a free specimen: the stress after the step
/// is the elastic response to ε = sym(L)·dt with L the exact velocity gradient at the drifted
/// positions. Returns the largest deviation over |σ_exact|.
fn linear_field_error(spec: &Specimen, auto: bool) -> f64 {
    let (young, nu) = (10e9, 0.25);
    let mut cfg = elastic(young, nu);
    cfg.auto_correction = auto;
    let mut s = GpdSolver::new(spec, 2500.0, &cfg, NONE, 1).unwrap();
    let dt = s.stable_dt();
    // A strain of order 1e-4 in one step.
    let a = Mat3::new(1.0, 0.3, -0.2, 0.1, -0.5, 0.4, 0.25, -0.15, 0.7) * (1e-4 / dt);
    {
        let p = s.particles_mut();
        for i in 0..p.len() {
            p.vel[i] = a * p.pos[i];
        }
    }
    s.step(dt, &mut Boundary::default());
    // Updated Lagrangian: the gradient is taken at the drifted positions x' = (I + A dt)x,
    // where v = A(I + A dt)⁻¹x'.
    let l = a * (Mat3::identity() + a * dt).try_inverse().unwrap();
    let eps = 0.5 * (l + l.transpose()) * dt;
    let k = young / (3.0 * (1.0 - 2.0 * nu));
    let g = young / (2.0 * (1.0 + nu));
    let tr = eps.trace();
    let want = (eps - Mat3::identity() * (tr / 3.0)) * (2.0 * g) + Mat3::identity() * (k * tr);
    let mut st = Vec::new();
    s.stress(&mut st);
    st.iter()
        .map(|x| (x - want).norm() / want.norm())
        .fold(0.0, f64::max)
}

/// A linear velocity field on the 8,000-sphere packing: with the automatic kernel correction
/// every particle, surface and corner ones included, gets the exact strain rate (stress to
/// 1e-6); without it (`auto_correction: false`) the surface particles are off by O(1).
#[test]
fn linear_field_gives_uniform_strain_on_a_packing() {
    let spec = cube_8000();
    let with = linear_field_error(spec, true);
    let without = linear_field_error(spec, false);
    println!(
        "8000-sphere packing, linear field: max stress error {with:.3e} with the automatic \
         kernel correction, {without:.3e} without"
    );
    assert!(with < 1e-6, "{with}");
    assert!(without > 1e-2, "{without}");
}

/// Period of the first longitudinal mode of the free 8,000-sphere cube with ν = 0 (no
/// lateral coupling, so the mode is one-dimensional and travels at the P-wave speed
/// c_p = sqrt((K + 4G/3)/ρ) = sqrt(E/ρ)), over 2L/c_p, less 1: the c_p error.
fn p_wave_error(form: MomentumForm) -> f64 {
    let spec = cube_8000();
    let (young, rho) = (1e9, 2000.0);
    let mut cfg = elastic(young, 0.0);
    cfg.momentum = form;
    let mut s = GpdSolver::new(spec, rho, &cfg, NONE, 1).unwrap();
    let (x0, l) = (spec.bbox_min.x, spec.bbox_max.x - spec.bbox_min.x);
    let t_exp = 2.0 * l / (young / rho).sqrt();
    let t = first_mode_period(&mut s, x0, l, t_exp);
    let err = t_exp / t - 1.0;
    println!(
        "8000-sphere cube, {form:?} momentum, first mode: T = {t:.6e} s, 2L/c_p = {t_exp:.6e} \
         s, c_p error {:.3}%",
        100.0 * err
    );
    err
}

/// The P-wave speed within 3% with the `Symmetric` momentum form (measured −0.007%).
#[test]
fn p_wave_speed_on_a_packing_within_3_percent() {
    let err = p_wave_error(MomentumForm::Symmetric);
    assert!(err.abs() < 0.03, "wave speed error {err}");
}

/// The same with the `Consistent` form (the default on packings): measured +1.55%. Fails
/// (+6.9%, +7.6%) when the residual's components normal to a free face are taken with the
/// run's truncated-support B (the mirrored exterior's traction), which stiffens the free
/// ends (docs/validation.md).
#[test]
fn p_wave_speed_consistent_form_within_3_percent() {
    let err = p_wave_error(MomentumForm::Consistent);
    assert!(err.abs() < 0.03, "wave speed error {err}");
}

/// The homogeneous rock of the peak tests: E = 10 GPa, ν = 0.25, nonlinear unified criterion
/// σc = 40 MPa, m = 10, b = 0.5, σt = 4 MPa, no heterogeneity.
fn rock() -> GpdConfig {
    let mut cfg = elastic(10e9, 0.25);
    cfg.criterion = Some(CriterionConfig::NonlinearUnified {
        sigma_c: 40e6,
        m: 10.0,
        s: 1.0,
        b: 0.5,
        tensile_strength: 4e6,
    });
    cfg
}

/// Loads the homogeneous cube `spec` to failure: returns (peak σ1, σ2 and σ3 at the peak,
/// the criterion's σ1 at those σ2, σ3). The axial strain rate is set so that the peak
/// strain (σ_crit/E) is reached in about `steps` steps; the peak is taken in the axial phase,
/// and the run stops at a 20% drop from a peak above a quarter of the criterion (not on the
/// ringing of the first platen contact).
fn peak(spec: &Specimen, loading: impl Fn(f64) -> LoadingConfig, steps: f64) -> [f64; 4] {
    let cfg = rock();
    let crit = saxum_gpd::criterion::from_config(cfg.criterion.as_ref().unwrap());
    let fx = [
        ef(ArtificialViscosity {
            alpha: 0.5,
            beta: 0.0,
        }),
        ef(ViscousDamping { ratio: 0.2 }),
        ef(KernelCorrection),
    ];
    let dt = GpdSolver::new(spec, 2500.0, &cfg, NONE, 1)
        .unwrap()
        .stable_dt();
    let rate = 40e6 / cfg.young / (steps * dt);
    let mut t = Test::new(spec, 2500.0, &cfg, &fx, &loading(rate));
    let mut best = [0.0f64; 4];
    let mut seen_half = false;
    for _ in 0..(6.0 * steps) as usize {
        t.step();
        if t.c.phase() != 1 {
            continue; // consolidation and the σ2 raise
        }
        let r = t.row();
        let half = 0.5 * (crit.strength(r.sig[1], r.sig[2], 1.0) - r.sig[2]);
        if !seen_half && r.sig[0] - r.sig[2] > half {
            seen_half = true;
            report_scatter(&t, r.sig[0]);
        }
        if r.sig[0] > best[0] {
            best = [
                r.sig[0],
                r.sig[1],
                r.sig[2],
                crit.strength(r.sig[1], r.sig[2], 1.0),
            ];
        } else if r.sig[0] < 0.8 * best[0] && best[0] > 0.25 * best[3] {
            break;
        }
    }
    best
}

/// Prints the stress scatter of the particles (5th, 50th and 95th percentiles and the
/// largest of −σ_yy/σ1, σ1 the platen stress) and the platen force balance (the axial loads of
/// the two y walls and their difference over their mean: the momentum the form does not
/// conserve, plus the inertia of the specimen).
fn report_scatter(t: &Test, sig1: f64) {
    let mut st = Vec::new();
    t.s.stress(&mut st);
    let mut r: Vec<f64> = st.iter().map(|s| -s[(1, 1)] / sig1).collect();
    r.sort_by(f64::total_cmp);
    let q = |f: f64| r[((r.len() - 1) as f64 * f).round() as usize];
    let loads: Vec<f64> =
        t.b.walls
            .iter()
            .filter(|w| w.axis == 1)
            .map(|w| w.normal_load())
            .collect();
    let (a, b) = (loads[0], loads[1]);
    println!(
        "  at σ1 = {:.2} MPa: σ_yy/σ1 p5 {:.3} p50 {:.3} p95 {:.3} max {:.3}; y-wall loads {:.4e} / {:.4e} N, imbalance {:.2e}",
        sig1 / 1e6,
        q(0.05),
        q(0.5),
        q(0.95),
        r[r.len() - 1],
        a,
        b,
        (a - b) / (0.5 * (a + b))
    );
}

fn uniaxial(rate: f64) -> LoadingConfig {
    LoadingConfig::Uniaxial {
        axis: Axis::Y,
        rate: Rate::StrainRate(rate),
        ramp_time: 0.0,
        platen_friction: 0.0,
    }
}

/// σ2 = 20, σ3 = 5 MPa, the servo targets of consolidation and the σ2 raise ramped over
/// 0.5 ms (about ten P-wave transits of the cube, as in the shipped true-triaxial scenes):
/// with a step target the servo walls meet the packing's rough faces at metres per second,
/// σ2 reads 22.8 MPa for one step against its 5 MPa consolidation target, and the impact
/// damages particles at the edges before any axial load (−35% on 2,000 and 8,000 spheres;
/// docs/validation.md).
fn true_triaxial(rate: f64) -> LoadingConfig {
    LoadingConfig::TrueTriaxial {
        axis1: Axis::Y,
        axis2: Axis::X,
        sigma2: 20e6,
        sigma3: 5e6,
        rate: Rate::StrainRate(rate),
        ramp_time: 0.0,
        servo: ServoConfig {
            ramp_time: 5e-4,
            ..ServoConfig::default()
        },
        platen_friction: 0.0,
    }
}

/// The peak of the homogeneous cube `spec` under the loading `lc` (`name` in the report)
/// against the criterion, within `tol`.
fn peak_within(spec: &Specimen, name: &str, lc: fn(f64) -> LoadingConfig, steps: f64, tol: f64) {
    let [s1, s2, s3, want] = peak(spec, lc, steps);
    let err = s1 / want - 1.0;
    println!(
        "{} spheres, {name}: peak σ1 = {:.3} MPa at σ2 = {:.3}, σ3 = {:.3} MPa; criterion \
         {:.3} MPa; error {:.2}%",
        spec.len(),
        s1 / 1e6,
        s2 / 1e6,
        s3 / 1e6,
        want / 1e6,
        100.0 * err
    );
    assert!(err.abs() < tol, "{name}: peak error {err}");
}

/// Uniaxial and true-triaxial (σ2 = 20, σ3 = 5 MPa) peaks of a homogeneous cube against the
/// criterion, within `tol`.
fn peaks_within(spec: &Specimen, steps: f64, tol: f64) {
    peak_within(spec, "uniaxial", uniaxial, steps, tol);
    peak_within(spec, "true triaxial", true_triaxial, steps, tol);
}

/// The same harness on a homogeneous 10³ simple-cubic lattice (kernel correction listed):
/// both peaks within 3% of the criterion (measured 0.38% and 0.06%; about 60 s, so
/// `#[ignore]`).
#[test]
#[ignore]
fn homogeneous_lattice_peaks_match_the_criterion() {
    let lat = box_lattice([10, 10, 10], 0.01, saxum_core::Vec3::zeros());
    peaks_within(&lat, 1500.0, 0.03);
}

/// The homogeneous 1,000-sphere packing with the default momentum form (`Consistent` on
/// packings): uniaxial and true-triaxial peaks within 3% of the criterion (measured −0.92%
/// and −1.99%; the `Symmetric` form peaks at −56% uniaxially, its stress scattering from
/// 0.57 to 1.36 of σ1 between the 5th and 95th percentiles in the elastic range, against
/// 0.993–1.006 with `Consistent`).
#[test]
fn homogeneous_packing_peaks_match_the_criterion() {
    let spec = packing([0.1, 0.1, 0.1], 1000, 1.5, 11);
    peaks_within(&spec, 1500.0, 0.03);
}

/// The homogeneous 8,000-sphere cube, uniaxial (as above; `#[ignore]`: 2–3 min): measured
/// −0.38% (−37% when part of the `Consistent` correction used the particle's own stress, an
/// instability at the free faces; docs/validation.md).
#[test]
#[ignore]
fn homogeneous_packing_uniaxial_peak_matches_the_criterion_8000() {
    peak_within(cube_8000(), "uniaxial", uniaxial, 3000.0, 0.03);
}

/// The homogeneous 8,000-sphere cube, true triaxial (`#[ignore]`: 4–5 min): measured
/// −1.93%. −35.5% with the servo's step targets (the walls' impact damages the edges) and,
/// with the ramped targets, −7.6% when q was kept from the first wall contact to the peak
/// (docs/validation.md, "GPD peaks on large packings").
#[test]
#[ignore]
fn homogeneous_packing_true_triaxial_peak_matches_the_criterion_8000() {
    peak_within(cube_8000(), "true triaxial", true_triaxial, 3000.0, 0.03);
}

/// The homogeneous 2,000-sphere cube of radius ratio 2 (as above; `#[ignore]`: 2 min):
/// measured −0.64% and −1.32% (true triaxial −34.5% with the servo's step targets, −3.2%
/// with q kept from the first wall contact; docs/validation.md).
#[test]
#[ignore]
fn homogeneous_packing_peaks_match_the_criterion_2000_ratio_2() {
    let spec = packing([0.1, 0.1, 0.1], 2000, 2.0, 11);
    peaks_within(&spec, 2000.0, 0.03);
}

/// Largest force on the interior particles of the 8,000-sphere packing after it has been
/// strained affinely (kinematically: v = A·x every step, 1% axial shortening along y with
/// 0.25% lateral extension in 100 steps) with the `Consistent` form and residual tolerance
/// `tol`, over |σ|·s_i² (the force of the stress on a cell face). A uniform stress
/// exerts no force on an interior particle when q belongs to the current positions.
fn interior_force_after_strain(tol: f64) -> (f64, u64) {
    let spec = cube_8000();
    let mut cfg = elastic(10e9, 0.25);
    cfg.residual_refresh = tol;
    let mut s = GpdSolver::new(spec, 2500.0, &cfg, NONE, 1).unwrap();
    let dt = s.stable_dt();
    let a = Mat3::from_diagonal(&saxum_core::Vec3::new(0.25, -1.0, 0.25)) * (1e-4 / dt);
    let mut b = Boundary::default();
    for _ in 0..100 {
        let p = s.particles_mut();
        let c = 0.5 * (spec.bbox_min + spec.bbox_max);
        for i in 0..p.len() {
            p.vel[i] = a * (p.pos[i] - c);
        }
        s.step(dt, &mut b);
    }
    // The mean stress and density on every particle, at rest; one step of a negligible dt
    // forms the forces of that uniform state at the strained positions.
    let mut st = Vec::new();
    s.stress(&mut st);
    let mean = st.iter().sum::<Mat3>() / st.len() as f64;
    let pm = -mean.trace() / 3.0;
    let dev = mean + Mat3::identity() * pm;
    let rho = s.state().mat.iter().map(|m| m.rho).sum::<f64>() / st.len() as f64;
    {
        let state = s.state_mut();
        for m in state.mat.iter_mut() {
            m.rho = rho;
            m.s = dev;
            m.p = pm;
        }
        for v in state.particles.vel.iter_mut() {
            *v = saxum_core::Vec3::zeros();
        }
    }
    s.step(1e-9 * dt, &mut b);
    s.stress(&mut st);
    let p = s.particles();
    let (mut lo, mut hi) = (p.pos[0], p.pos[0]);
    for x in &p.pos {
        lo = lo.inf(x);
        hi = hi.sup(x);
    }
    let vol = &s.state().vol;
    let mut worst = 0.0f64;
    let mut n = 0;
    for i in 0..p.len() {
        let cell = vol[i].cbrt();
        let margin = 4.0 * cell;
        let inside = (0..3).all(|k| p.pos[i][k] - lo[k] > margin && hi[k] - p.pos[i][k] > margin);
        if inside {
            n += 1;
            worst = worst.max(p.force[i].norm() / (st[i].norm() * cell * cell));
        }
    }
    assert!(n > 1000, "{n} interior particles");
    (worst, s.residual_refreshes())
}

/// The `Consistent` form's residual q follows the deformation: after a 1% affine strain a
/// uniform stress leaves the interior particles of a packing (nearly) without force with the
/// default tolerance ε_q = 1e-3, while q kept from the undeformed specimen leaves a
/// residual force of the order of the strain times the pair terms (measured below; the
/// cause of the −7.6% true-triaxial peak of the 8,000-sphere cube, docs/validation.md).
#[test]
fn consistent_residual_follows_the_deformation() {
    let (kept, n_kept) = interior_force_after_strain(1.0);
    let (fresh, n_fresh) = interior_force_after_strain(1e-3);
    println!(
        "after 1% strain: largest interior force / (|σ| s²) {kept:.3e} with q of the \
         undeformed specimen ({n_kept} computations), {fresh:.3e} with ε_q = 1e-3 ({n_fresh})"
    );
    assert!(n_kept == 1 && n_fresh >= 10, "{n_kept} {n_fresh}");
    assert!(fresh < 0.1 * kept, "{fresh} vs {kept}");
}
