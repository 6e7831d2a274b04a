//! Effect composition: a scene lists the physics it calls for, and only those cost anything.
//!
//! An effect is declared once, in one file, by two parts:
//! * its **scene entry** ([`EffectParams`]): the parameters as written in the scene (a serde
//!   type), their validation, and what kind of effect it is ([`EffectKind`]);
//! * its **run-time part**: an [`Effect`] that declares the [`Stage`]s it runs in
//!   ([`StageMask`]) and the optional state it needs ([`Needs`]), or a term that a method
//!   compiles into one of its passes (its scene entry says so with [`EffectKind::Method`] and
//!   the method reports it with [`Placement::PairTerm`]).
//!
//! Effects that act on the common body state (masses, velocities, forces: gravity, viscous
//! damping, body forces) are written once against [`BodyState`] and run under every method
//! ([`EffectKind::Body`]); a method accepts them by implementing [`BodyState`] for its state.
//! Effects that only make sense for one method live in that method's crate, and the method
//! accepts the types it registers (it downcasts [`EffectKind::Method`]).
//!
//! A solver builds one [`EffectSet`] from the scene at setup: effects are stored once, each
//! stage keeps the list of effects registered for it, and state is allocated only when some
//! listed effect (or the method itself) needs it. An effect the scene does not list is never
//! constructed, so it allocates nothing and adds no work, not even a branch per particle.
//!
//! The **order of stages** is owned by [`crate::step`]; the order of effects within one stage
//! is the order of the scene list. Dispatch is once per effect per stage per step; each effect
//! loops over particles or pairs itself in monomorphic code.

use crate::scene::Validator;
use crate::ParticleSet;
use std::any::Any;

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
///
/// An effect holds its parameters and scratch buffers only: what evolves from step to step
/// (an energy account, a history) lives in `S`, which checkpoints serialise
/// ([`crate::Solver::save_state`]); a resumed run rebuilds the effects from the scene.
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

    /// The effects with their stages, in scene order.
    pub fn active(&self) -> Vec<ActiveEffect> {
        self.effects
            .iter()
            .map(|e| ActiveEffect {
                name: e.name(),
                placement: Placement::of(e.stages(), e.needs()),
            })
            .collect()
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

/// The state every method exposes to the effects written once for all methods: the particles
/// (positions, velocities, forces, masses, flags; rotation when allocated), the reference
/// frequency of the lowest specimen mode, and the energy account of damping.
pub trait BodyState {
    /// The particles.
    fn particles_mut(&mut self) -> &mut ParticleSet;
    /// The particles, read only.
    fn particles(&self) -> &ParticleSet;
    /// Reference angular frequency of the lowest specimen mode (rad/s), `π·sqrt(E/ρ)/L_max`.
    fn omega_ref(&self) -> f64;
    /// Density of the solid (kg/m³): a particle's volume is its mass over this density.
    fn density(&self) -> f64;
    /// Adds energy removed by a dissipative effect (J).
    fn add_damped(&mut self, energy: f64);
    /// Adds work done on the particles by a body force (J).
    fn add_body_work(&mut self, energy: f64);
}

/// An effect written once for every method, on the common body state.
pub type BodyEffect = Box<dyn Effect<dyn BodyState>>;

/// What kind of effect a scene entry is, to the method that runs it.
pub enum EffectKind<'a> {
    /// Written once against [`BodyState`]; every method runs it (built here).
    Body(BodyEffect),
    /// Owned by a method: the method that registered this type downcasts it; the others
    /// reject it.
    Method(&'a dyn Any),
}

/// The scene entry of an effect: its parameters as written in the scene.
pub trait EffectParams: Any + std::fmt::Debug + Send + Sync {
    /// The name as written in scenes (`Gravity`).
    fn name(&self) -> &'static str;
    /// Checks the parameters; `path` is the entry's field path (`effects[2]`).
    fn validate(&self, _v: &mut Validator, _path: &str) {}
    /// What kind of effect this is (a body effect is built by this call).
    fn kind(&self) -> EffectKind<'_>;
}

/// Where an active effect runs in the step, for reports (`saxum info`).
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Placement {
    /// At these stages, through the effect set.
    Stages(StageMask),
    /// At these stages, its loop fused with the named solver loop (same arithmetic).
    Fused(StageMask, &'static str),
    /// A term compiled into the named passes of the method (pair loops).
    PairTerm(&'static str),
    /// No stage: it only allocates state (e.g. rotational degrees of freedom).
    State(Needs),
}

impl Placement {
    /// The placement of an effect that runs at `stages` (none: it only allocates `needs`).
    pub fn of(stages: StageMask, needs: Needs) -> Placement {
        if stages == StageMask::NONE {
            Placement::State(needs)
        } else {
            Placement::Stages(stages)
        }
    }
}

impl std::fmt::Display for Placement {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let stages = |m: &StageMask| {
            Stage::ALL
                .iter()
                .filter(|s| m.contains(**s))
                .map(|s| format!("{s:?}"))
                .collect::<Vec<_>>()
                .join("+")
        };
        match self {
            Placement::Stages(m) => write!(f, "stage {}", stages(m)),
            Placement::Fused(m, with) => write!(f, "stage {} (fused with {with})", stages(m)),
            Placement::PairTerm(passes) => write!(f, "pair term ({passes})"),
            Placement::State(n) => {
                if n.contains(Needs::ROTATION) {
                    f.write_str("state: rotational degrees of freedom")
                } else {
                    f.write_str("state")
                }
            }
        }
    }
}

/// An active effect of a solver: its name and where it runs.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ActiveEffect {
    /// The name as written in the scene.
    pub name: &'static str,
    /// Where it runs.
    pub placement: Placement,
}

/// A [`BodyEffect`] run on a method's state `S` (which implements [`BodyState`]).
pub struct OnBody(pub BodyEffect);

impl<S: BodyState + 'static> Effect<S> for OnBody {
    fn name(&self) -> &'static str {
        self.0.name()
    }
    fn stages(&self) -> StageMask {
        self.0.stages()
    }
    fn needs(&self) -> Needs {
        self.0.needs()
    }
    fn apply(&mut self, stage: Stage, state: &mut S, dt: f64) {
        self.0.apply(stage, state as &mut dyn BodyState, dt)
    }
}

/// What a method does with one of its own effects when it builds a scene's list.
pub enum Owned<S: ?Sized> {
    /// Runs through the stage lists.
    Staged(Box<dyn Effect<S>>),
    /// Kept by the method (fused into a loop, compiled into a pass); placed as given.
    Kept(Placement),
}

/// Why a scene's effect list cannot be built.
#[derive(Debug, Clone, PartialEq)]
pub enum ListError {
    /// The effect is listed twice.
    Duplicate(&'static str),
    /// A parameter is invalid: (field path, message).
    Invalid(String, String),
    /// The method does not run this effect.
    Unsupported(&'static str),
}

/// Builds the effect list of a method with state `S`, in scene order: rejects duplicates,
/// validates each entry (`effects[k]` paths), runs body effects on `S` through [`OnBody`],
/// and hands method effects to `own`, which returns `None` for a type the method does not
/// register. Returns the stage set and every active effect with its placement.
pub fn build_list<S: BodyState + 'static>(
    list: &[&dyn EffectParams],
    mut own: impl FnMut(&dyn Any) -> Option<Owned<S>>,
) -> Result<(EffectSet<S>, Vec<ActiveEffect>), ListError> {
    if let Some(name) = duplicate(list) {
        return Err(ListError::Duplicate(name));
    }
    let mut staged: Vec<Box<dyn Effect<S>>> = Vec::new();
    let mut active = Vec::new();
    for (k, e) in list.iter().enumerate() {
        let mut v = Validator::default();
        e.validate(&mut v, &format!("effects[{k}]"));
        if let Some((field, message)) = v.errors.into_iter().next() {
            return Err(ListError::Invalid(field, message));
        }
        let owned = match e.kind() {
            EffectKind::Body(b) => Owned::Staged(Box::new(OnBody(b))),
            EffectKind::Method(any) => own(any).ok_or(ListError::Unsupported(e.name()))?,
        };
        let placement = match owned {
            Owned::Staged(fx) => {
                let p = Placement::of(fx.stages(), fx.needs());
                staged.push(fx);
                p
            }
            Owned::Kept(p) => p,
        };
        active.push(ActiveEffect {
            name: e.name(),
            placement,
        });
    }
    Ok((EffectSet::new(staged), active))
}

/// A shared scene entry, for programs, tests and benches that build a solver directly.
pub type Entry = std::sync::Arc<dyn EffectParams>;

/// An empty effect list.
pub const NONE: &[Entry] = &[];

/// `e` as an [`Entry`] of a solver's effect list.
pub fn entry<T: EffectParams>(e: T) -> Entry {
    std::sync::Arc::new(e)
}

/// Rejects an effect listed twice (the first duplicate's name).
pub fn duplicate(list: &[&dyn EffectParams]) -> Option<&'static str> {
    list.iter()
        .enumerate()
        .find(|(k, e)| list[..*k].iter().any(|o| o.name() == e.name()))
        .map(|(_, e)| e.name())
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
