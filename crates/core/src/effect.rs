//! Effect composition: a scene lists the physics it calls for, and only those cost anything.
//!
//! An [`Effect`] declares the [`Stage`]s it runs in ([`StageMask`]) and the optional state it
//! needs ([`Needs`]: rotation, per-particle stress, ...). A solver builds one [`EffectSet`]
//! from the scene at setup: effects are stored once, each stage keeps the list of effects
//! registered for it, and state is allocated only when some listed effect (or the method
//! itself) needs it. An effect the scene does not list is never constructed, so it allocates
//! nothing and adds no work — not even a branch per particle.
//!
//! The **order of stages is fixed in code** by the solver's `step` (see the solver docs); the
//! order of effects within one stage is the order of the scene list. Dispatch is once per
//! effect per stage per step; each effect loops over particles or pairs itself in monomorphic
//! code (a virtual call per pair was 2–5× slower in the field's benchmarks).

/// Points of a time step at which effects can run, in execution order.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Stage {
    /// After the drift, before forces are computed (e.g. imposed kinematics).
    PreForce = 0,
    /// Adds body or pair forces to the accumulators, after the method's own forces.
    Force = 1,
    /// Modifies the accumulated forces before the velocity kick (e.g. local damping).
    PostForce = 2,
    /// After the step is complete (e.g. diagnostics).
    PostStep = 3,
}

impl Stage {
    /// All stages in execution order.
    pub const ALL: [Stage; 4] = [
        Stage::PreForce,
        Stage::Force,
        Stage::PostForce,
        Stage::PostStep,
    ];
}

/// A set of stages.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct StageMask(pub u8);

impl StageMask {
    /// No stage.
    pub const NONE: StageMask = StageMask(0);
    /// The mask of one stage.
    pub const fn of(s: Stage) -> StageMask {
        StageMask(1 << s as u8)
    }
    /// Union.
    pub const fn with(self, s: Stage) -> StageMask {
        StageMask(self.0 | 1 << s as u8)
    }
    /// True when `s` is in the mask.
    pub const fn contains(self, s: Stage) -> bool {
        self.0 & (1 << s as u8) != 0
    }
}

/// Optional state an effect needs the solver to allocate and maintain.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Needs(pub u32);

impl Needs {
    /// Nothing beyond positions, velocities and forces.
    pub const NONE: Needs = Needs(0);
    /// Angular velocity, torque and inertia (rotational degrees of freedom).
    pub const ROTATION: Needs = Needs(1);
    /// Per-particle stress tensors maintained every step.
    pub const STRESS: Needs = Needs(2);
    /// Per-particle damage.
    pub const DAMAGE: Needs = Needs(4);
    /// Union.
    pub const fn with(self, o: Needs) -> Needs {
        Needs(self.0 | o.0)
    }
    /// True when all of `o` is needed.
    pub const fn contains(self, o: Needs) -> bool {
        self.0 & o.0 == o.0
    }
}

/// One physics term or numerical treatment acting on solver state `S`.
pub trait Effect<S: ?Sized>: Send {
    /// Short name (as written in the scene), for reports and timers.
    fn name(&self) -> &'static str;
    /// Stages this effect runs in.
    fn stages(&self) -> StageMask;
    /// State it needs allocated.
    fn needs(&self) -> Needs {
        Needs::NONE
    }
    /// Runs the effect at `stage` over the whole state; `dt` is the step (s).
    fn apply(&mut self, stage: Stage, state: &mut S, dt: f64);
}

/// The effects of one simulation, with per-stage dispatch lists built once.
pub struct EffectSet<S: ?Sized> {
    effects: Vec<Box<dyn Effect<S>>>,
    by_stage: [Vec<usize>; 4],
}

impl<S: ?Sized> Default for EffectSet<S> {
    fn default() -> Self {
        EffectSet {
            effects: Vec::new(),
            by_stage: Default::default(),
        }
    }
}

impl<S: ?Sized> EffectSet<S> {
    /// Builds the set; per-stage lists keep the order of `effects`.
    pub fn new(effects: Vec<Box<dyn Effect<S>>>) -> Self {
        let mut by_stage: [Vec<usize>; 4] = Default::default();
        for (k, e) in effects.iter().enumerate() {
            for s in Stage::ALL {
                if e.stages().contains(s) {
                    by_stage[s as usize].push(k);
                }
            }
        }
        EffectSet { effects, by_stage }
    }

    /// Union of what the effects need.
    pub fn needs(&self) -> Needs {
        self.effects
            .iter()
            .fold(Needs::NONE, |n, e| n.with(e.needs()))
    }

    /// Names of the effects, in scene order.
    pub fn names(&self) -> Vec<&'static str> {
        self.effects.iter().map(|e| e.name()).collect()
    }

    /// True when no effect runs at `stage`.
    pub fn is_empty_at(&self, stage: Stage) -> bool {
        self.by_stage[stage as usize].is_empty()
    }

    /// Number of effects.
    pub fn len(&self) -> usize {
        self.effects.len()
    }

    /// True when the set is empty.
    pub fn is_empty(&self) -> bool {
        self.effects.is_empty()
    }

    /// Runs every effect registered at `stage`.
    #[inline]
    pub fn run(&mut self, stage: Stage, state: &mut S, dt: f64) {
        for &k in &self.by_stage[stage as usize] {
            self.effects[k].apply(stage, state, dt);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    struct Count(&'static str, StageMask);
    impl Effect<Vec<&'static str>> for Count {
        fn name(&self) -> &'static str {
            self.0
        }
        fn stages(&self) -> StageMask {
            self.1
        }
        fn needs(&self) -> Needs {
            Needs::ROTATION
        }
        fn apply(&mut self, stage: Stage, log: &mut Vec<&'static str>, _dt: f64) {
            log.push(if stage == Stage::Force {
                self.0
            } else {
                "post"
            });
        }
    }

    #[test]
    fn dispatch_follows_stage_masks() {
        let mut set = EffectSet::new(vec![
            Box::new(Count("a", StageMask::of(Stage::Force))) as Box<dyn Effect<_>>,
            Box::new(Count(
                "b",
                StageMask::of(Stage::Force).with(Stage::PostStep),
            )),
        ]);
        let mut log = Vec::new();
        set.run(Stage::PreForce, &mut log, 0.0);
        assert!(log.is_empty());
        set.run(Stage::Force, &mut log, 0.0);
        set.run(Stage::PostStep, &mut log, 0.0);
        assert_eq!(log, vec!["a", "b", "post"]);
        assert!(set.needs().contains(Needs::ROTATION));
        assert!(set.is_empty_at(Stage::PostForce));
        let empty: EffectSet<Vec<&'static str>> = EffectSet::new(vec![]);
        assert_eq!(empty.needs(), Needs::NONE);
    }
}
