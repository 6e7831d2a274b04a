//! Plausibility warnings: values a scene accepts (the run is well defined) but that are
//! almost certainly not what a rock-mechanics user meant. Printed by `check` and `run` (to
//! stderr, `warning: FILE:LINE:COL: field `F`: ...`); they never refuse a scene.
//!
//! Every threshold is in [`TABLE`] with its reason; the checks name the entry they apply.

/// One plausibility rule: values outside `[lo, hi]` draw a warning with `reason`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Plausible {
    /// What the rule is about, in words.
    pub what: &'static str,
    /// Lowest plausible value.
    pub lo: f64,
    /// Highest plausible value.
    pub hi: f64,
    /// Why values outside draw a warning.
    pub reason: &'static str,
}

/// Elastic modulus of a rock (Pa).
pub const MODULUS: Plausible = Plausible {
    what: "elastic modulus (Pa)",
    lo: 1e6,
    hi: 1e12,
    reason: "rock moduli lie between about 1 GPa and 200 GPa; below 1 MPa is most likely a \
             missing exponent (`young: 16` for 16e9)",
};
/// Poisson's ratio.
pub const POISSON: Plausible = Plausible {
    what: "Poisson's ratio",
    lo: -1.0,
    hi: 0.49,
    reason: "at 0.49 and above the material is nearly incompressible: the bulk modulus and \
             the P-wave speed grow without bound, so the time step collapses",
};
/// Tensile strength (Pa).
pub const TENSILE: Plausible = Plausible {
    what: "tensile strength (Pa)",
    lo: f64::MIN_POSITIVE,
    hi: f64::INFINITY,
    reason: "a tensile strength of 0 breaks every bond (or fails every particle) at the first \
             tension, so the specimen falls apart at once",
};
/// Time-step safety factor (DEM `timestep_safety`, GPD `courant`).
pub const STEP_SAFETY: Plausible = Plausible {
    what: "time-step safety factor",
    lo: 1e-3,
    hi: 1.0,
    reason: "below 1e-3 the run takes over 100 times more steps than the usual 0.1–0.5 for \
             the same result",
};
/// Density (kg/m³).
pub const DENSITY: Plausible = Plausible {
    what: "density (kg/m³)",
    lo: 100.0,
    hi: 30_000.0,
    reason: "rocks and minerals lie between about 1000 and 22,600 kg/m³ (osmium); fine if the \
             masses are scaled on purpose",
};
/// Magnitude of the gravitational acceleration (m/s²).
pub const GRAVITY: Plausible = Plausible {
    what: "gravitational acceleration (m/s²)",
    lo: 0.0,
    hi: 1e3,
    reason: "100 times the Earth's 9.81 m/s²; a centrifuge model reaches a few hundred g at \
             most",
};
/// Platen speed as a fraction of the P-wave speed of the material.
pub const PLATEN_SPEED: Plausible = Plausible {
    what: "platen speed / P-wave speed",
    lo: 0.0,
    hi: 0.01,
    reason: "above 1% of the P-wave speed the platen drives a stress wave through the specimen \
             (an impact, not a quasi-static test): the peak depends on the rate",
};

/// Every rule, for the documentation and the tests.
pub const TABLE: [Plausible; 7] = [
    MODULUS,
    POISSON,
    TENSILE,
    STEP_SAFETY,
    DENSITY,
    GRAVITY,
    PLATEN_SPEED,
];

impl Plausible {
    /// The warning for `x`, or None when it is plausible (or not finite: refused elsewhere).
    pub fn warning(&self, x: f64) -> Option<String> {
        (x.is_finite() && !(x >= self.lo && x <= self.hi)).then(|| {
            let range = match (self.lo.is_finite() && self.lo > 0.0, self.hi.is_finite()) {
                (true, true) => format!("[{}, {}]", short(self.lo), short(self.hi)),
                (true, false) => "> 0".to_string(),
                (false, _) => format!("<= {}", short(self.hi)),
            };
            format!(
                "{} is an implausible {} (plausible: {range}): {}",
                short(x),
                self.what,
                self.reason
            )
        })
    }
}

/// `x` in plain notation (6 decimals, trailing zeros dropped) between 1e-3 and 1e6, else in
/// scientific notation (4 decimals).
fn short(x: f64) -> String {
    if x == 0.0 || (1e-3..1e6).contains(&x.abs()) {
        let t = format!("{x:.6}");
        t.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        format!("{x:.4e}")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_rule_warns_outside_and_not_inside() {
        let cases = [
            (MODULUS, 16.0, 16e9),
            (POISSON, 0.49999, 0.25),
            (TENSILE, 0.0, 10e6),
            (STEP_SAFETY, 1e-9, 0.5),
            (DENSITY, 1e-3, 2700.0),
            (GRAVITY, 1e12, 9.81),
            (PLATEN_SPEED, 0.2, 1e-5),
        ];
        assert_eq!(cases.len(), TABLE.len());
        for (rule, bad, good) in cases {
            let w = rule
                .warning(bad)
                .unwrap_or_else(|| panic!("{}: no warning", rule.what));
            assert!(w.contains(rule.what) && w.contains(rule.reason), "{w}");
            assert_eq!(rule.warning(good), None, "{}", rule.what);
            assert_eq!(rule.warning(f64::NAN), None);
        }
    }
}
