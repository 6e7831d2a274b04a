//! Scene parameters of GPD (seed 000; REFERENCE §3–4). Choices that the seed copy does not
//! confirm are named options, marked **\[reconstructed\]**, with the default stated here.

use saxum_core::effect::EffectParams;
use saxum_core::scene::{MethodSpec, Validator};
use saxum_core::specimen::{Preview, Specimen, SpecimenConfig};
use saxum_core::Solver;
use serde::{Deserialize, Serialize};

/// SPH kernel.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum KernelKind {
    /// Cubic B-spline, support 2h, 3D normalisation 3/(2πh³).
    CubicSpline,
    /// Wendland C2, support 2h.
    WendlandC2,
}

/// Strength criterion (compression positive, σ1 ≥ σ2 ≥ σ3).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub enum CriterionConfig {
    /// Mohr–Coulomb with a tension cut-off.
    MohrCoulomb {
        /// Cohesion c (Pa).
        cohesion: f64,
        /// Friction angle φ (degrees).
        friction_deg: f64,
        /// Tensile strength σ_t (Pa), the cut-off.
        tensile_strength: f64,
    },
    /// Linear unified strength criterion (Yu 1991).
    LinearUnified {
        /// Uniaxial compressive strength σc (Pa).
        sigma_c: f64,
        /// Friction angle φ (degrees), k = (1+sin φ)/(1−sin φ).
        friction_deg: f64,
        /// Weight b ∈ [0, 1] of σ2 (0: Mohr–Coulomb, 1: twin shear).
        b: f64,
        /// Tensile strength σ_t (Pa).
        tensile_strength: f64,
    },
    /// Nonlinear (Hoek–Brown type) unified criterion [reconstructed form].
    NonlinearUnified {
        /// σc (Pa).
        sigma_c: f64,
        /// Hoek–Brown m.
        m: f64,
        /// Hoek–Brown s (1 for intact rock).
        s: f64,
        /// Weight b ∈ [0, 1].
        b: f64,
        /// Tensile strength σ_t (Pa).
        tensile_strength: f64,
    },
}

/// RFPA-type elastic-brittle damage \[reconstructed\].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DamageConfig {
    /// Residual strength coefficient λ (0.1).
    #[serde(default = "default_residual")]
    pub residual: f64,
    /// Ultimate tensile strain as a multiple of the tensile threshold strain (ε_tu = η ε_t0);
    /// the crack-band law has its own (ε_u = 2G_f/(σt h)).
    #[serde(default = "default_ultimate")]
    pub ultimate_tensile_ratio: f64,
    /// Damage at which a particle counts as cracked (pairs between cracked particles become
    /// compression-only), under the drop and the per-particle linear law; with the
    /// crack-band law a particle is cracked at the end of its softening
    /// ([`DamageLaw::cracked`](crate::damage::DamageLaw::cracked)).
    #[serde(default = "default_crack_damage")]
    pub crack_damage: f64,
    /// Closed cracks carry pressure: the pressure of a damaged particle in compression keeps
    /// the undamaged bulk modulus (true, default) instead of (1 − D)K \[reconstructed\].
    #[serde(default = "yes")]
    pub unilateral: bool,
    /// How a failed particle's strength falls to the residual (`Drop`, default: at once, the
    /// RFPA elastic-brittle law) \[reconstructed\].
    #[serde(default)]
    pub softening: Softening,
}

/// Post-peak branch of the damage law, as the stress–strain response of one particle under
/// monotonic loading (r = ε/ε0, the strain over the threshold strain of its branch; λ the
/// residual): σ/σ_peak = g(r), with D = 1 − g(r)/r (`damage` module docs).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub enum Softening {
    /// g = λ: the stress drops to the residual at the threshold (RFPA, Zhu & Tang 2004).
    #[default]
    Drop,
    /// g = max(λ, 1 − (1 − λ)(r − 1)/(κ − 1)): the stress falls linearly from the peak to the
    /// residual, reached at the softening ratio κ = ε_r/ε0 (> 1); no jump, so a failing
    /// particle sheds its load over a strain interval instead of in one step
    /// \[reconstructed\]. κ comes from one of two forms:
    /// * `Linear(fracture_energy: G_f, compressive_fracture_energy: G_c)`, the crack-band
    ///   law (Bažant & Oh 1983), the form to use: κ per particle and branch from a fracture
    ///   energy and the band width h = n_b·V_i^(1/d) (n_b = `band_width` cell sizes),
    ///   κ = λ + 2GE/(σp² h), so the energy dissipated per unit crack area is G at any
    ///   resolution; the tensile branch softens to zero (λ = 0) at ε_u = 2G_f/(σt h);
    /// * `Linear(strain_ratio: κ)`: one κ for every particle and both branches, not
    ///   regularised (the energy dissipated in a damage band scales with the particle size).
    Linear {
        /// Tensile fracture energy G_f (J/m²) of the crack-band law.
        #[serde(default)]
        fracture_energy: Option<f64>,
        /// Fracture energy G_c (J/m²) of the shear/compression branch of the crack-band
        /// law: the energy dissipated per unit band area to the end of its softening, where
        /// the residual is reached.
        #[serde(default)]
        compressive_fracture_energy: Option<f64>,
        /// Width n_b of the crack band in cell sizes, h_i = n_b·V_i^(1/d) (default 2: a crack
        /// opens between two cracked particles, so a band takes two rows of fully softened
        /// particles; measured in the tension bar, docs/validation.md) \[option\].
        #[serde(default)]
        band_width: Option<f64>,
        /// κ = ε_r/ε0 of the per-particle (unregularised) law.
        #[serde(default)]
        strain_ratio: Option<f64>,
    },
}

impl Softening {
    /// κ of the per-particle linear law; 1 for `Drop` and for the crack-band law.
    pub fn strain_ratio(&self) -> f64 {
        match self {
            Softening::Linear {
                strain_ratio: Some(k),
                fracture_energy: None,
                ..
            } => *k,
            _ => 1.0,
        }
    }

    /// The fracture energies of the crack-band law (None for `Drop` and the per-particle
    /// law; a missing G_c, refused by the validation, reads 0).
    pub fn crack_band(&self) -> Option<crate::damage::CrackBand> {
        match *self {
            Softening::Linear {
                fracture_energy: Some(g),
                compressive_fracture_energy: c,
                band_width: w,
                ..
            } => Some(crate::damage::CrackBand {
                tensile: g,
                compressive: c.unwrap_or(0.0),
                width: w.unwrap_or(DEFAULT_BAND_WIDTH),
            }),
            _ => None,
        }
    }
}

/// The default width of the crack band in cell sizes (`Softening::Linear::band_width`).
pub const DEFAULT_BAND_WIDTH: f64 = 2.0;

fn default_residual() -> f64 {
    0.1
}
fn default_ultimate() -> f64 {
    5.0
}
fn default_crack_damage() -> f64 {
    0.95
}

impl Default for DamageConfig {
    fn default() -> Self {
        DamageConfig {
            residual: default_residual(),
            ultimate_tensile_ratio: default_ultimate(),
            crack_damage: default_crack_damage(),
            unilateral: true,
            softening: Softening::Drop,
        }
    }
}

/// Weibull heterogeneity P(u) = 1 − exp(−(u/u0)^m) of particle properties.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WeibullConfig {
    /// Homogeneity index m (1.5–10).
    pub m: f64,
    /// Apply to strength.
    #[serde(default = "yes")]
    pub strength: bool,
    /// Apply to the elastic modulus.
    #[serde(default = "yes")]
    pub modulus: bool,
    /// Scale the draws so that their mean is the input value (u0 = value/Γ(1 + 1/m)); false
    /// (default, RFPA convention) uses the input value as the Weibull scale u0
    /// \[reconstructed\].
    #[serde(default)]
    pub normalize_mean: bool,
}

fn yes() -> bool {
    true
}

/// How GPD particles meet the rigid (frictionless) walls.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub enum GpdBoundaryConfig {
    /// **Mirror (ghost) particles** (default) \[reconstructed\]: a frictionless wall is a plane
    /// of symmetry. Every particle j within the kernel support 2h of a wall in contact has
    /// an image j' reflected across the wall plane: position and velocity mirrored about the
    /// (moving) wall, same mass and volume, stress and correction matrix reflected
    /// (σ' = RσR, B' = RBR, R the reflection). Images enter the kernel correction, the
    /// velocity gradient, continuity and the momentum equation of the real particles, so
    /// particles next to a wall see a full support (no kernel deficiency at the platens); the
    /// wall load is the normal part of the force the images exert. A wall is in contact while
    /// its load is compressive; it lets go when the load would pull, and comes back into
    /// contact when a particle's deformed cell face (λ_i·dx/2 from its centre, λ_i its
    /// stretch along the normal) reaches it. `wall.stiffness` reports
    /// `factor`·2(K_i + 4G_i/3)·A/dx per first-layer particle (A = dx^(d−1); the stress
    /// response of a cell of length dx squeezed by twice the wall displacement), the bound
    /// the servo relies on.
    Mirror {
        /// Multiplier of the reported contact stiffness (default 1).
        #[serde(default = "one")]
        factor: f64,
    },
    /// A frictionless penalty F = k·δ on the particles whose half cell overlaps the wall,
    /// δ = dx/2 − d (d the distance of the centre to the wall), k = factor·E_i·A/(dx/2), the
    /// spring standing for the half cell of material between centre and wall. The SPH
    /// particle already carries that half cell's strain energy, so it counts twice, and the
    /// particles next to the wall have a one-sided support (their stress lags the wall load):
    /// an elastic cube measures E too stiff and ν and K too low, by amounts that shrink with
    /// the layer count (figures in docs/validation.md). For comparison with `Mirror`.
    Penalty {
        /// Stiffness multiplier.
        factor: f64,
    },
}

fn one() -> f64 {
    1.0
}

impl Default for GpdBoundaryConfig {
    fn default() -> Self {
        GpdBoundaryConfig::Mirror { factor: 1.0 }
    }
}

impl GpdBoundaryConfig {
    /// The stiffness multiplier.
    pub fn factor(&self) -> f64 {
        match *self {
            GpdBoundaryConfig::Mirror { factor } | GpdBoundaryConfig::Penalty { factor } => factor,
        }
    }
}

/// GPD parameters (SI units).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GpdConfig {
    /// Young's modulus E (Pa).
    pub young: f64,
    /// Poisson's ratio ν.
    pub poisson: f64,
    /// Kernel.
    #[serde(default = "default_kernel")]
    pub kernel: KernelKind,
    /// Smoothing length over the particle spacing, h/dx (1.2–1.5): the lattice spacing dx,
    /// or on a packing or an import each particle's cell size V_i^(1/3) (h_i = h_over_dx·
    /// V_i^(1/3), pairs use (h_i + h_j)/2; `solver::setup`).
    #[serde(default = "default_h")]
    pub h_over_dx: f64,
    /// Courant factor C of dt = C·min h/(c_p + |v|).
    #[serde(default = "default_courant")]
    pub courant: f64,
    /// Strength criterion; None runs purely elastic.
    #[serde(default)]
    pub criterion: Option<CriterionConfig>,
    /// Damage law settings.
    #[serde(default)]
    pub damage: DamageConfig,
    /// Weibull heterogeneity; None is homogeneous.
    #[serde(default)]
    pub heterogeneity: Option<WeibullConfig>,
    /// Wall treatment.
    #[serde(default)]
    pub boundary: GpdBoundaryConfig,
    /// Spatial dimension: 3 (default) or 2 (plane strain, particles in the z = const plane,
    /// masses and forces per unit thickness; for the 2D verification cases of REFERENCE §5).
    #[serde(default = "default_dimension")]
    pub dimension: u32,
    /// Kernel-gradient cache tolerance ε, a fraction of the lattice spacing \[option\]: the
    /// pair gradients ∇W_ij (and the artificial-stress factors) are recomputed when some
    /// particle has moved more than ε·dx/2 since they were last computed (so no pair
    /// separation changed by more than ε·dx), and at every neighbour-list rebuild. 0 (the
    /// default) recomputes them every step: the exact updated-Lagrangian form. The
    /// velocity gradient, continuity, viscosity, crack opening and wall images always use
    /// the current positions and velocities. Range [0, 0.1].
    #[serde(default)]
    pub gradient_refresh: f64,
    /// Kernel correction on irregular sets (default true): on a specimen that is not a
    /// lattice (a packing or an import) the kernel-gradient correction runs even when the
    /// effect list does not name `KernelCorrection` (`saxum info` lists it as automatic);
    /// false leaves it to the effect list. On a lattice it runs only when listed.
    #[serde(default = "yes")]
    pub auto_correction: bool,
    /// Form of the stress divergence in the momentum equation (default `Auto`: `Symmetric`
    /// on a lattice, `Consistent` on a packing or an import).
    #[serde(default)]
    pub momentum: MomentumForm,
    /// Strain tolerance ε_q of the `Consistent` form's residual q (default 1e-3): q is
    /// recomputed from the current positions when the wall contacts change and when the
    /// stretch λ_ia of some undamaged particle along an axis has changed by more than ε_q
    /// since q was last computed (normal strains along the axes; shear and rotation do not
    /// trigger it). q is a small sum of large pair terms, so it drifts by
    /// about (pair terms / q)·ε, tens of times the strain ε: kept from the first contact
    /// to the peak (strain ≈ 1%) it scattered the stress of a homogeneous 8,000-sphere cube
    /// by 8% and moved its true-triaxial peak by −7.6% (docs/validation.md, "GPD peaks on
    /// large packings"). 0 recomputes q every step; 1 keeps it from one wall contact change to
    /// the next. Range [0, 1].
    #[serde(default = "default_residual_refresh")]
    pub residual_refresh: f64,
}

fn default_residual_refresh() -> f64 {
    1e-3
}

/// Form of the stress divergence of the momentum equation.
///
/// `Symmetric` is F_i = m_i Σ_j m_j (σ_i/ρ_i² B_i + σ_j/ρ_j² B_j)·∇_iW_ij (B = I without the
/// kernel correction): work-conjugate to the corrected velocity gradient and antisymmetric in
/// i, j, so it conserves linear momentum exactly (Bonet & Lok 1999, "Variational and momentum
/// preservation aspects of Smooth Particle Hydrodynamic formulations", CMAME 180, 97–115).
/// It is zeroth-order inconsistent: for a uniform stress σ it leaves
/// F_i = m_i (σ/ρ²)·q_i with q_i = Σ_j m_j (B_i + B_j)∇_iW_ij, which vanishes inside a
/// lattice (by symmetry) and at its free faces gives the surface traction, but on an
/// irregular set is a random force of order σ·V_i/h_i on every particle: a packing under
/// uniform loading settles with a scattered stress (σ_yy/σ1 from 0.57 to 1.36 between the 5th
/// and 95th percentiles on a 1,000-sphere cube; docs/validation.md) and fails early.
///
/// `Consistent` subtracts that residual: F_i = F_i^sym − m_i (σ̄_i/ρ̄_i²)·q_i, with
/// q_i = Σ_j m_j (B_i + B_j)∇_iW_ij over the real pairs, the images of the walls in contact
/// and virtual mirror images across the free faces of the specimen (of these only the
/// components along the axes they are mirrored across), except along the normal of a free
/// face within the support, where q_i takes the component of the same sum with B from every
/// face mirrored (the noise of the irregular set without the truncated support), and σ̄/ρ̄²
/// the Shepard average Σ_j V_j W_ij (σ_j/ρ_j²)/Σ_j V_j W_ij over the support (the particle
/// itself included). A uniform stress then exerts no force on a particle with a full
/// support, and at a free face no tangential force and the normal force of the symmetric
/// form less its noise; the stress divergence is exact for constant fields, the zeroth-order
/// consistency that Randles & Libersky 1996 ("Smoothed particle hydrodynamics: some recent
/// improvements and applications", CMAME 139, 375–408) obtain with the difference form
/// Σ_j V_j (σ_j − σ_i)·∇̃W_ij, which would lose the free-face traction. The averaged
/// stress keeps the correction off the particle-scale modes: with the particle's own σ_i in
/// any part of the correction, a particle near a free face has a non-symmetric
/// self-stiffness and its non-affine displacement grows exponentially at constant load
/// (docs/validation.md). The correction is left out on particles
/// whose damage reached the crack damage, and q is recomputed from the current positions
/// when the wall contacts change and when the deformation since its last computation
/// exceeds `residual_refresh` (`solver/consistency.rs`). On a cylinder the curved face
/// has no mirror, so q_i = 0 on the particles whose support reaches it. The form is not
/// antisymmetric: total momentum is conserved to Σ_i m_i (σ̄_i/ρ̄_i²)·q_i (measured: the two
/// platen loads of a 1,000-sphere cube differ by 5e-5 of their mean, docs/validation.md).
/// The mirror-wall loads are scaled by κ = A/A^img (the face area over the image load of a
/// unit stress), since with this form the near-wall particles balance a uniform stress
/// against their residual and the bare image load of a rough packing face reads about 15%
/// low.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum MomentumForm {
    /// `Symmetric` on a lattice, `Consistent` on any other specimen.
    #[default]
    Auto,
    /// The antisymmetric (momentum-conserving) form.
    Symmetric,
    /// The symmetric form less its zeroth-order residual on the undeformed specimen.
    Consistent,
}

fn default_dimension() -> u32 {
    3
}

fn default_kernel() -> KernelKind {
    KernelKind::CubicSpline
}
fn default_h() -> f64 {
    1.3
}
fn default_courant() -> f64 {
    0.25
}

impl GpdConfig {
    /// Checks the values; `p` is the field path prefix.
    pub fn validate(&self, v: &mut Validator, p: &str) {
        v.positive(&format!("{p}.young"), self.young);
        v.check(
            &format!("{p}.poisson"),
            self.poisson > -1.0 && self.poisson < 0.5,
            || format!("must be in (-1, 0.5), got {}", self.poisson),
        );
        v.in_range(&format!("{p}.h_over_dx"), self.h_over_dx, 0.8, 3.0);
        v.check(
            &format!("{p}.momentum"),
            !(self.dimension == 2 && self.momentum == MomentumForm::Consistent),
            || "Consistent needs dimension 3 (its mirror images are 3D)".to_string(),
        );
        v.check(
            &format!("{p}.courant"),
            self.courant > 0.0 && self.courant <= 1.0,
            || format!("must be in (0, 1], got {}", self.courant),
        );
        if let Some(c) = &self.criterion {
            let q = format!("{p}.criterion");
            match c {
                CriterionConfig::MohrCoulomb {
                    cohesion,
                    friction_deg,
                    tensile_strength,
                } => {
                    v.positive(&format!("{q}.cohesion"), *cohesion);
                    v.in_range(&format!("{q}.friction_deg"), *friction_deg, 0.0, 89.0);
                    v.non_negative(&format!("{q}.tensile_strength"), *tensile_strength);
                }
                CriterionConfig::LinearUnified {
                    sigma_c,
                    friction_deg,
                    b,
                    tensile_strength,
                } => {
                    v.positive(&format!("{q}.sigma_c"), *sigma_c);
                    v.in_range(&format!("{q}.friction_deg"), *friction_deg, 0.0, 89.0);
                    v.in_range(&format!("{q}.b"), *b, 0.0, 1.0);
                    v.non_negative(&format!("{q}.tensile_strength"), *tensile_strength);
                }
                CriterionConfig::NonlinearUnified {
                    sigma_c,
                    m,
                    s,
                    b,
                    tensile_strength,
                } => {
                    v.positive(&format!("{q}.sigma_c"), *sigma_c);
                    v.positive(&format!("{q}.m"), *m);
                    v.in_range(&format!("{q}.s"), *s, 0.0, 1.0);
                    v.in_range(&format!("{q}.b"), *b, 0.0, 1.0);
                    v.non_negative(&format!("{q}.tensile_strength"), *tensile_strength);
                }
            }
        }
        v.in_range(
            &format!("{p}.damage.residual"),
            self.damage.residual,
            0.0,
            1.0,
        );
        v.check(
            &format!("{p}.damage.ultimate_tensile_ratio"),
            self.damage.ultimate_tensile_ratio > 1.0,
            || format!("must be > 1, got {}", self.damage.ultimate_tensile_ratio),
        );
        self.validate_linear(v, &format!("{p}.damage.softening.Linear"));
        v.in_range(
            &format!("{p}.damage.crack_damage"),
            self.damage.crack_damage,
            0.0,
            1.0,
        );
        if let Some(w) = &self.heterogeneity {
            v.in_range(&format!("{p}.heterogeneity.m"), w.m, 0.5, 100.0);
        }
        v.in_range(
            &format!("{p}.gradient_refresh"),
            self.gradient_refresh,
            0.0,
            0.1,
        );
        v.in_range(
            &format!("{p}.residual_refresh"),
            self.residual_refresh,
            0.0,
            1.0,
        );
        v.check(
            &format!("{p}.dimension"),
            self.dimension == 2 || self.dimension == 3,
            || format!("must be 2 or 3, got {}", self.dimension),
        );
        v.positive(&format!("{p}.boundary.factor"), self.boundary.factor());
        use saxum_core::scene::plausible::{MODULUS, POISSON, STEP_SAFETY, TENSILE};
        v.plausible(&MODULUS, &format!("{p}.young"), self.young);
        v.plausible(&POISSON, &format!("{p}.poisson"), self.poisson);
        v.plausible(&STEP_SAFETY, &format!("{p}.courant"), self.courant);
        if let Some(
            CriterionConfig::MohrCoulomb {
                tensile_strength: t,
                ..
            }
            | CriterionConfig::LinearUnified {
                tensile_strength: t,
                ..
            }
            | CriterionConfig::NonlinearUnified {
                tensile_strength: t,
                ..
            },
        ) = &self.criterion
        {
            v.plausible(&TENSILE, &format!("{p}.criterion.tensile_strength"), *t);
        }
    }
}

impl GpdConfig {
    /// Checks the linear softening law at `q` (`….damage.softening.Linear`): one of its two
    /// forms, the crack-band law with both fracture energies > 0 and a band width in [1, 10]
    /// cells, or the per-particle law with 1 < κ < `ultimate_tensile_ratio`.
    fn validate_linear(&self, v: &mut Validator, q: &str) {
        let Softening::Linear {
            fracture_energy,
            compressive_fracture_energy: compressive,
            band_width,
            strain_ratio,
        } = self.damage.softening
        else {
            return;
        };
        if let Some(w) = band_width {
            let f = format!("{q}.band_width");
            v.in_range(&f, w, 1.0, 10.0);
            v.check(&f, fracture_energy.is_some(), || {
                format!("belongs to the crack-band law: give fracture_energy too, got {w}")
            });
        }
        match (fracture_energy, strain_ratio) {
            (None, None) => v.check(q, false, || {
                "needs fracture_energy and compressive_fracture_energy (J/m², the crack-band \
                 law) or strain_ratio (the per-particle law)"
                    .to_string()
            }),
            (Some(_), Some(k)) => v.check(&format!("{q}.strain_ratio"), false, || {
                format!(
                    "the crack-band law (fracture_energy) sets the softening ratio of each \
                     particle from its size; give strain_ratio only without fracture_energy, \
                     got {k}"
                )
            }),
            _ => {}
        }
        let fc = format!("{q}.compressive_fracture_energy");
        match (fracture_energy, compressive) {
            (Some(g), c) => {
                v.positive(&format!("{q}.fracture_energy"), g);
                match c {
                    Some(c) => v.positive(&fc, c),
                    None => v.check(&fc, false, || {
                        "the crack-band law needs the fracture energy of the shear/compression \
                         branch too (J/m², the energy dissipated per unit band area to the end \
                         of its softening)"
                            .to_string()
                    }),
                }
            }
            (None, Some(c)) => v.check(&fc, false, || {
                format!("belongs to the crack-band law: give fracture_energy too, got {c}")
            }),
            (None, None) => {}
        }
        if let (Some(k), None) = (strain_ratio, fracture_energy) {
            let f = format!("{q}.strain_ratio");
            v.check(&f, k.is_finite() && k > 1.0, || {
                format!("must be finite and > 1, got {k}")
            });
            let eta = self.damage.ultimate_tensile_ratio;
            v.check(&f, k < eta, || {
                format!(
                    "must be below damage.ultimate_tensile_ratio ({eta}): the tensile branch \
                     is fully damaged at that ratio, got {k}"
                )
            });
        }
    }

    /// The snap-back limit of the crack-band law on the specimen `g` (`damage` module docs):
    /// for the mean material (scale 1) and the specimen's largest cell s, each branch's
    /// softening ratio κ = λ + 2GE/(σp² h), h = n_b·s, must exceed 1, with σp = σt on the
    /// tensile branch (λ = 0) and the uniaxial compressive strength on the shear branch.
    fn validate_crack_band(&self, g: &Preview, v: &mut Validator, path: &str) {
        let (Some(band), Some(c)) = (self.damage.softening.crack_band(), &self.criterion) else {
            return;
        };
        let cell = largest_cell(g);
        let h = band.width * cell;
        let (e, lam) = (self.young, self.damage.residual);
        let crit = crate::criterion::from_config(c);
        let q = format!("{path}.damage.softening.Linear");
        let branches = [
            (
                "fracture_energy",
                band.tensile,
                crit.tensile_strength(),
                0.0,
                "σt",
            ),
            (
                "compressive_fracture_energy",
                band.compressive,
                crit.strength(0.0, 0.0, 1.0),
                lam,
                "σc",
            ),
        ];
        for (field, gf, peak, res, name) in branches {
            let ok = [gf, peak, e, h, res].iter().all(|x| x.is_finite())
                && gf > 0.0
                && peak > 0.0
                && h > 0.0;
            if !ok {
                continue;
            }
            let kappa = crate::damage::CrackBand::ratio(gf, res, peak, e, h);
            v.check(&format!("{q}.{field}"), kappa > 1.0, || {
                let g_min = (1.0 - res) * peak * peak * h / (2.0 * e);
                let s_max = 2.0 * e * gf / ((1.0 - res) * peak * peak * band.width);
                format!(
                    "snap-back: with the largest cell size {cell:.4e} m of this specimen (band \
                     width h = {h:.4e} m), {name} = {peak:e} Pa and E = {e:e} Pa the \
                     softening ratio κ = λ + 2GE/({name}²h) is {kappa:.4} ≤ 1 (the band would \
                     soften faster than it unloads); needs {field} > {g_min:.4e} J/m² or cells \
                     smaller than {s_max:.4e} m, got {gf}"
                )
            });
        }
    }
}

/// The largest cell size V_i^(1/3) that `solver::setup` gives a particle of the previewed
/// specimen: the spacing of a lattice; r_max·(V/Σr³)^(1/3) on a packing (Σr³ from the count
/// and the uniform radius distribution, V the shape volume) or an import (exact Σr³, V the
/// bounding box of the sphere surfaces).
fn largest_cell(g: &Preview) -> f64 {
    if let Some(sp) = &g.spheres {
        let sum_r3: f64 = sp.radii.iter().map(|r| r * r * r).sum();
        return g.rmax * (sp.reference_volume() / sum_r3).cbrt();
    }
    match (&g.shape, g.exact) {
        (Some(shape), false) => {
            let (a, b) = (g.rmin, g.rmax);
            let mean_r3 = if b > a {
                (b.powi(4) - a.powi(4)) / (4.0 * (b - a))
            } else {
                a * a * a
            };
            b * (shape.volume() / (g.count as f64 * mean_r3)).cbrt()
        }
        _ => 2.0 * g.rmax,
    }
}

impl MethodSpec for GpdConfig {
    fn name(&self) -> &'static str {
        "gpd"
    }
    fn validate(&self, v: &mut Validator, path: &str) {
        GpdConfig::validate(self, v, path)
    }
    /// GPD runs on every specimen kind in 3D; a 2D run (`dimension: 2`) needs a `Lattice`
    /// (the volumes of an irregular set are shares of a 3D volume).
    fn validate_specimen(&self, specimen: &SpecimenConfig, v: &mut Validator) {
        let kind = match specimen {
            SpecimenConfig::Lattice { .. } => return,
            SpecimenConfig::Packing { .. } => "Packing",
            SpecimenConfig::Import { .. } => "Import",
        };
        v.check("specimen", self.dimension == 3, || {
            format!("the gpd method with dimension 2 needs a Lattice specimen, got {kind}")
        });
    }
    /// The snap-back limit of the crack-band softening on the specimen's largest particle.
    fn validate_geometry(&self, g: &Preview, v: &mut Validator, path: &str) {
        self.validate_crack_band(g, v, path);
    }
    fn accepts(&self, effect: &dyn EffectParams) -> bool {
        crate::effects::accepts(effect)
    }
    /// The P-wave modulus `K + 4G/3` of the (mean) material.
    fn modulus(&self) -> f64 {
        let k = self.young / (3.0 * (1.0 - 2.0 * self.poisson));
        let g = self.young / (2.0 * (1.0 + self.poisson));
        k + 4.0 * g / 3.0
    }
    fn build(
        &self,
        specimen: &Specimen,
        density: f64,
        effects: &[&dyn EffectParams],
        seed: u64,
    ) -> Result<Box<dyn Solver>, String> {
        crate::GpdSolver::new(specimen, density, self, effects, seed)
            .map(|s| Box::new(s) as Box<dyn Solver>)
            .map_err(|e| format!("gpd setup: {e}"))
    }
}
