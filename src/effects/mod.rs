//! The effects a scene may list: one line per effect, naming its scene-entry type wherever
//! it is defined (shared body effects in `saxum_core::effects`, method effects in their
//! method crate, effects of this crate in this folder).
//!
//! Which methods run an effect follows from the effect and the methods, not from this list: a
//! body effect ([`saxum_core::EffectKind::Body`], written once on
//! [`saxum_core::BodyState`]) runs under every method; a method effect runs under the method
//! that registered its type (`saxum_dem::effects`, `saxum_gpd::effects`), and the scene
//! check rejects it under any other, naming the effect and the method.

/// Declares the local effect modules (files of this folder) and the scene's effect enum.
macro_rules! registry {
    (
        elsewhere { $( $(#[$vm:meta])* $var:ident ( $ty:ty ) ),* $(,)? }
        here { $( $(#[$lm:meta])* $lvar:ident ( $lmod:ident :: $lty:ident ) ),* $(,)? }
    ) => {
        $( mod $lmod; pub use $lmod::$lty; )*
        saxum_core::effect_registry! {
            /// One entry of a scene's `effects` list.
            pub enum EffectConfig {
                $( $(#[$vm])* $var($ty), )*
                $( $(#[$lm])* $lvar($lmod::$lty), )*
            }
        }
    };
}

registry! {
    elsewhere {
        /// Rotational degrees of freedom of the spheres (bonded DEM).
        Rotation(saxum_dem::effects::Rotation),
        /// Cundall's non-viscous local damping (bonded DEM).
        LocalDamping(saxum_dem::effects::LocalDamping),
        /// Mass-proportional viscous damping (every method).
        ViscousDamping(saxum_core::effects::ViscousDamping),
        /// Uniform body force per unit mass (every method).
        Gravity(saxum_core::effects::Gravity),
        /// Monaghan artificial viscosity (GPD pair term).
        ArtificialViscosity(saxum_gpd::effects::ArtificialViscosity),
        /// Monaghan–Gray artificial stress against the tensile instability (GPD pair term).
        ArtificialStress(saxum_gpd::effects::ArtificialStress),
        /// Randles–Libersky kernel-gradient correction (GPD).
        KernelCorrection(saxum_gpd::effects::KernelCorrection),
    }
    here {
        /// A uniform force per unit volume (every method).
        BodyForce(body_force::BodyForce),
    }
}
