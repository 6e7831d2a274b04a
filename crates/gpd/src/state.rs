//! The GPD state: per-particle material constants ([`Props`]), evolving material state
//! ([`MatState`]) and the state that effects act on ([`GpdState`]: particles plus the GPD
//! fields). The effects and the solver both work on it; it depends on neither.

use saxum_core::{Mat3, ParticleSet, Vec3};

/// Per-particle material constants.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Props {
    /// Young's modulus E_i (Pa), after heterogeneity.
    pub young: f64,
    /// Bulk modulus K_i (Pa).
    pub bulk: f64,
    /// Shear modulus G_i (Pa).
    pub shear: f64,
    /// P-wave speed sqrt((K + 4G/3)/ρ0) (m/s).
    pub cp: f64,
    /// Reference density ρ0 (kg/m³).
    pub rho0: f64,
    /// Strength factor (multiplies σc, c and σt).
    pub strength: f64,
}

/// Per-particle evolving material state.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct MatState {
    /// Density ρ (kg/m³).
    pub rho: f64,
    /// Effective (undamaged) deviatoric stress S̃ (Pa).
    pub s: Mat3,
    /// Effective pressure p̃ = K(ρ/ρ0 − 1) (Pa, compression positive).
    pub p: f64,
    /// Damage D.
    pub d: f64,
    /// Compressive threshold strain εc0 (0 until the first shear failure).
    pub eps_c0: f64,
    /// Crack crossing of this step: 0 none, 1 tensile, 2 shear.
    pub crossed: u8,
    /// Stretch λ of the particle's cell along x, y, z (current/initial length), integrated
    /// from the diagonal of the velocity gradient; places the cell faces for the walls.
    pub stretch: Vec3,
}

/// The state that effects act on: particles plus the GPD fields.
#[derive(serde::Serialize, serde::Deserialize)]
pub struct GpdState {
    /// Particles (slot order).
    pub particles: ParticleSet,
    /// Material constants per slot.
    pub props: Vec<Props>,
    /// Material state per slot.
    pub mat: Vec<MatState>,
    /// Nominal stress over ρ², σ/ρ² (tension positive), per slot.
    pub sig_rho2: Vec<Mat3>,
    /// Current volume m/ρ per slot (m³, or m² in 2D).
    pub vol: Vec<f64>,
    /// Whether each particle counts as cracked ([`DamageLaw::cracked`] of its damage, refreshed
    /// with the volumes), for the pair loops.
    ///
    /// [`DamageLaw::cracked`]: crate::damage::DamageLaw::cracked
    pub cracked: Vec<bool>,
    /// Lattice spacing dx, or the mean cell size V_i^(1/3) of an irregular set (m).
    pub dx: f64,
    /// Spatial dimension.
    pub dim: usize,
    /// Reference angular frequency of the lowest specimen mode (rad/s).
    pub omega_ref: f64,
    /// Energy removed by damping so far (J).
    pub damped: f64,
    /// Work of body forces so far (J).
    pub body_work: f64,
    /// Energy released by damage so far (J).
    pub fracture: f64,
    /// Energy taken by the artificial viscosity of the particle pairs and of the wall-image
    /// pairs so far (J).
    #[serde(default)]
    pub viscosity: f64,
    /// Work done by the particles against the artificial-stress pair forces so far (J).
    #[serde(default)]
    pub artificial_stress: f64,
    /// Damage per slot at the end of the last step (for the released energy).
    pub dmg_prev: Vec<f64>,
}
