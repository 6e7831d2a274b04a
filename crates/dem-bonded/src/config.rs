//! Scene parameters of the bonded-particle DEM (seed 001, Table 2; Scholtès & Donzé 2013).

use saxum_core::effect::EffectParams;
use saxum_core::scene::{MethodSpec, Validator};
use saxum_core::specimen::{Preview, Specimen};
use saxum_core::Solver;
use serde::{Deserialize, Serialize};

/// How bonds are created at setup: `D_eq ≤ γ_int·(R_x + R_y)` (seed 001, eq. 1).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum Interaction {
    /// A given interaction range γ_int (≥ 1).
    Range(f64),
    /// Solve γ_int so the mean coordination (bonds per particle) reaches this N.
    Coordination(f64),
}

/// The relative velocity whose tangential part times dt is the shear increment Δu_s of a
/// pair x–y (centre distance D, normal n from x to y).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub enum ShearIncrement {
    /// Yade's default (`ScGeom::getIncidentVel` with `avoidGranularRatcheting = true`,
    /// after McNamara et al. 2008): `α(v_y − v_x) − (R_x ω_x + R_y ω_y) × n` with
    /// `α = (R_x + R_y)/D`. The branches are the sphere radii, so a closed cycle of
    /// rotations and normal translations leaves no shear force (no ratcheting); the
    /// translational part of a bond longer than touching is stiffened by α.
    #[default]
    AvoidRatcheting,
    /// The velocity of the contact point (Yade's `avoidGranularRatcheting = false`):
    /// `(v_y − v_x) − (l_x ω_x + l_y ω_y) × n`, lever arms `l_x = (D + R_x − R_y)/2`,
    /// `l_y = D − l_x` to the midpoint of the gap or overlap. Objective: a rigid rotation of
    /// a bonded pair gives no shear increment even when `D ≠ R_x + R_y`.
    ContactPoint,
}

/// Micro-parameters of the bonded law (SI units).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DemConfig {
    /// Equivalent elastic modulus Y (Pa): k_n = 2Y·R_xR_y/(R_x+R_y) (eq. 3).
    pub young: f64,
    /// Stiffness ratio P = k_s/k_n, in (0, 1].
    pub stiffness_ratio: f64,
    /// Interparticle tensile strength t (Pa): F_n,max = t·A_int.
    pub tensile_strength: f64,
    /// Cohesion c (Pa): F_s,max = c·A_int + F_n·tan φ (eq. 5).
    pub cohesion: f64,
    /// Bond friction angle φ (degrees).
    pub friction_deg: f64,
    /// Friction angle of broken bonds and new contacts (degrees); defaults to `friction_deg`
    /// (Yade JCFpm's residualFrictionAngle default).
    #[serde(default)]
    pub residual_friction_deg: Option<f64>,
    /// Bond creation rule.
    pub interaction: Interaction,
    /// The shear increment formula (default: Yade's [`ShearIncrement::AvoidRatcheting`]).
    #[serde(default)]
    pub shear_increment: ShearIncrement,
    /// Safety factor s of the P-wave time step dt = s·R_min·sqrt(ρ/Y).
    #[serde(default = "default_safety")]
    pub timestep_safety: f64,
    /// Verlet skin for new-contact detection, as a fraction of R_min.
    #[serde(default = "default_skin")]
    pub skin: f64,
}

fn default_safety() -> f64 {
    0.5
}
fn default_skin() -> f64 {
    0.3
}

impl DemConfig {
    /// Checks the values; `p` is the field path prefix.
    pub fn validate(&self, v: &mut Validator, p: &str) {
        v.positive(&format!("{p}.young"), self.young);
        v.check(
            &format!("{p}.stiffness_ratio"),
            self.stiffness_ratio > 0.0 && self.stiffness_ratio <= 1.0,
            || format!("must be in (0, 1], got {}", self.stiffness_ratio),
        );
        v.non_negative(&format!("{p}.tensile_strength"), self.tensile_strength);
        v.non_negative(&format!("{p}.cohesion"), self.cohesion);
        v.in_range(&format!("{p}.friction_deg"), self.friction_deg, 0.0, 89.0);
        if let Some(r) = self.residual_friction_deg {
            v.in_range(&format!("{p}.residual_friction_deg"), r, 0.0, 89.0);
        }
        match self.interaction {
            Interaction::Range(g) => v.in_range(&format!("{p}.interaction"), g, 1.0, 3.0),
            Interaction::Coordination(n) => v.in_range(&format!("{p}.interaction"), n, 1.0, 30.0),
        }
        v.check(
            &format!("{p}.timestep_safety"),
            self.timestep_safety > 0.0 && self.timestep_safety <= 1.0,
            || format!("must be in (0, 1], got {}", self.timestep_safety),
        );
        v.in_range(&format!("{p}.skin"), self.skin, 0.0, 2.0);
        use saxum_core::scene::plausible::{MODULUS, STEP_SAFETY, TENSILE};
        v.plausible(&MODULUS, &format!("{p}.young"), self.young);
        v.plausible(
            &TENSILE,
            &format!("{p}.tensile_strength"),
            self.tensile_strength,
        );
        v.plausible(
            &STEP_SAFETY,
            &format!("{p}.timestep_safety"),
            self.timestep_safety,
        );
    }

    /// Residual (contact) friction angle in degrees.
    pub fn residual_friction(&self) -> f64 {
        self.residual_friction_deg.unwrap_or(self.friction_deg)
    }
}

impl MethodSpec for DemConfig {
    fn name(&self) -> &'static str {
        "dem"
    }
    fn validate(&self, v: &mut Validator, path: &str) {
        DemConfig::validate(self, v, path)
    }
    /// A target coordination needs `N ≤ n − 1` (every pair bonded) and, on an imported
    /// packing, is solved as at setup ([`crate::setup::detect_bonds`]), so an unreachable one
    /// is refused before the run.
    fn validate_geometry(&self, g: &Preview, v: &mut Validator, path: &str) {
        let Interaction::Coordination(target) = self.interaction else {
            return;
        };
        let f = format!("{path}.interaction");
        let most = g.count.saturating_sub(1) as f64;
        v.check(&f, target <= most, || {
            format!(
                "a mean coordination of {target} needs more than {} spheres (at most n − 1 = \
                 {most} bonds per sphere with every pair bonded), got Coordination({target})",
                g.count
            )
        });
        if let (Some(sp), true) = (&g.spheres, v.errors.is_empty()) {
            if let Err(e) = crate::setup::detect_bonds(&sp.centers, &sp.radii, self.interaction) {
                v.check(&f, false, || e.to_string());
            }
        }
    }
    fn accepts(&self, effect: &dyn EffectParams) -> bool {
        crate::effects::accepts(effect)
    }
    /// Y, the modulus of the contact law (the platen contacts use it too).
    fn modulus(&self) -> f64 {
        self.young
    }
    fn build(
        &self,
        specimen: &Specimen,
        density: f64,
        effects: &[&dyn EffectParams],
        seed: u64,
    ) -> Result<Box<dyn Solver>, String> {
        crate::DemSolver::new(specimen, density, self, effects, seed)
            .map(|s| Box::new(s) as Box<dyn Solver>)
            .map_err(|e| format!("dem setup: {e}"))
    }
}
