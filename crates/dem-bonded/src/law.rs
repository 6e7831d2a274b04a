//! The bonded contact law of Scholtès & Donzé (2013) as in Yade's JCFpm (seed 001, eqs 2–5;
//! Yade 2023.02a `Law2_ScGeom_JCFpmPhys_JointedCohesiveFrictionalPM::go`, `ScGeom`).
//!
//! For a pair x–y with centre distance D, unit normal n = (x_y − x_x)/D:
//!
//! * **normal** (eqs 2–3): `F_n = k_n·(D_eq − D)` (compression positive),
//!   `k_n = 2Y·R_xR_y/(R_x + R_y)`; D_eq is the centre distance when the interaction was
//!   created (Yade's `initD`): at setup for a bond, at the first touching step for a contact;
//! * **shear** (eq. 4): incremental, `F_s ← rot(F_s) + k_s·Δu_s`, `k_s = P·k_n`, where `rot`
//!   is Yade's `ScGeom::rotate`: rotate by the change of normal (`F_s −= F_s × (n_old × n)`),
//!   then by the mean spin about the normal (`F_s −= F_s × (½dt·n·(ω_x + ω_y))·n`), then
//!   remove the remaining normal component. `Δu_s` is the tangential part of a relative
//!   velocity times dt, chosen by [`ShearIncrement`]: by default Yade's
//!   `α(v_y − v_x) − (R_x ω_x + R_y ω_y) × n`, `α = (R_x + R_y)/D`; or the contact-point
//!   velocity `(v_y − v_x) − (l_x ω_x + l_y ω_y) × n`;
//! * **contact point**: Yade's ScGeom midpoint of the gap/overlap, at `l_x = (D + R_x − R_y)/2`
//!   from x and `l_y = (D + R_y − R_x)/2` from y (`l_x + l_y = D`): the torque lever arms;
//! * **strength**: `A_int = π·min(R_x, R_y)²`; tensile break (mode I) when `t > 0` and
//!   `−F_n > t·A_int`; shear break (mode II) when `|F_s| > c·A_int + F_n·tan φ` (eq. 5),
//!   strict inequalities as in Yade, so `t = 0` means no tensile limit and a bond with
//!   `c = 0` holds until its shear force exceeds the friction;
//! * **after a tensile break** the interaction is erased (no force in that step); the same
//!   pair, while the spheres overlap, is a new contact created at zero force, its D_eq the
//!   distance of its first step (Yade erases it and its collider recreates it);
//! * **after a shear break** the bond keeps its D_eq and the intact friction angle, its
//!   shear force clipped to the limit it broke at, with no cohesion; it is erased when the
//!   spheres move apart past D_eq (`D > D_eq`, Yade's `D < 0`);
//! * **contacts** (never bonded, or the pairs of erased interactions): compression from
//!   their D_eq, Coulomb slip `|F_s| ≤ F_n·tan φ_res`; erased as soon as `D > D_eq`, and
//!   created again at zero force when the spheres touch (`D < R_x + R_y`). An erased
//!   interaction is marked by `D_eq =` [`OPEN`]; it carries no force and no shear history.
//!
//! [`interact`] is the scalar reference implementation of this law, one interaction at a
//! time. The solver evaluates bonds and contacts with the blocked, branch-free form of the
//! same law (the `bonds` module, built on the helpers of this one; this module depends on
//! none of the others), which a unit test holds to [`interact`] bit for bit in every regime
//! (intact, tensile and shear breakage, sliding, erased and recreated contacts).
//!
//! Sign convention of the evaluated values: `Eval::f` is the force **on x** (the first sphere),
//! `−f` acts on y; `Eval::t = n × F_s`, so the torques are `l_x·t` on x and `l_y·t` on y
//! (`Eval::la`, `Eval::lb`). `k_n` and the strength limits `t·A_int`, `c·A_int` are precomputed
//! per interaction ([`Par`]) and passed in.

pub use crate::config::ShearIncrement;
use saxum_core::Vec3;

/// State code of an interaction: intact bond.
pub const INTACT: u8 = 0;
/// State code: bond broken in tension (now frictional).
pub const BROKEN_TENSILE: u8 = 1;
/// State code: bond broken in shear (now frictional).
pub const BROKEN_SHEAR: u8 = 2;
/// State code: new (never bonded) frictional contact.
pub const CONTACT: u8 = 3;
/// Transient code set by the kernel: broke in tension this step.
pub const JUST_TENSILE: u8 = 5;
/// Transient code set by the kernel: broke in shear this step.
pub const JUST_SHEAR: u8 = 6;

/// `D_eq` of an erased interaction (no force, no shear history) until its spheres touch
/// again and it is created anew.
pub const OPEN: f64 = f64::NEG_INFINITY;

/// Persistent state of one interaction (bond or contact).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Inter {
    /// First sphere (slot), `a < b`.
    pub a: u32,
    /// Second sphere (slot).
    pub b: u32,
    /// Equilibrium distance D_eq (m): the centre distance at creation, [`OPEN`] while erased.
    pub d_eq: f64,
    /// Shear force on `a` (N), in the tangent plane of `nrm`.
    pub fs: Vec3,
    /// Unit normal of the last evaluation (a → b).
    pub nrm: Vec3,
    /// State code ([`INTACT`], [`BROKEN_TENSILE`], ...).
    pub state: u8,
    /// Friction coefficient of the shear limit: `tan φ` of a bond (intact, or broken in shear
    /// and not yet erased), `tan φ_res` of a contact.
    pub tan: f64,
}

/// Result of one evaluation of [`interact`].
#[derive(Debug, Clone, Copy)]
pub struct Eval {
    /// Total force on `a` (N); `−f` on `b`.
    pub f: Vec3,
    /// `n × F_s` (N); torques are `l_a·t` on `a` and `l_b·t` on `b`.
    pub t: Vec3,
    /// Lever arm l_a (m): distance from the centre of `a` to the contact point.
    pub la: f64,
    /// Lever arm l_b (m) from the centre of `b`; `l_a + l_b = D`.
    pub lb: f64,
    /// 1 when a bond broke in this call, else 0.
    pub broke: u32,
}

/// Micro-parameters of the law, derived once from the scene.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Law {
    /// Y (Pa).
    pub young: f64,
    /// P = k_s/k_n.
    pub ratio: f64,
    /// t (Pa).
    pub tensile: f64,
    /// c (Pa).
    pub cohesion: f64,
    /// tan φ of bonds.
    pub tan_phi: f64,
    /// tan φ_res of contacts (new, or created anew after a bond was erased).
    pub tan_res: f64,
    /// The shear increment formula.
    pub shear: ShearIncrement,
}

impl Law {
    /// `k_n = 2Y·R_xR_y/(R_x + R_y)` (eq. 3).
    #[inline(always)]
    pub fn kn(&self, ra: f64, rb: f64) -> f64 {
        2.0 * self.young * ra * rb / (ra + rb)
    }
    /// `A_int = π·min(R_x, R_y)²`.
    #[inline(always)]
    pub fn area(ra: f64, rb: f64) -> f64 {
        let r = ra.min(rb);
        std::f64::consts::PI * r * r
    }
    /// The per-interaction constants of a pair of radii `ra`, `rb`.
    pub fn par(&self, ra: f64, rb: f64) -> Par {
        let area = Law::area(ra, rb);
        Par {
            kn: self.kn(ra, rb),
            ft: self.tensile * area,
            fc: self.cohesion * area,
        }
    }
}

/// Constants of one interaction, precomputed when it is created ([`Law::par`]).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Par {
    /// k_n (N/m), [`Law::kn`].
    pub kn: f64,
    /// Tensile limit `t·A_int` (N).
    pub ft: f64,
    /// Cohesive part of the shear limit `c·A_int` (N).
    pub fc: f64,
}

/// The first sphere `a` of the interactions evaluated in a row (all interactions of one
/// particle as `a`), loaded once by the caller instead of once per interaction.
#[derive(Debug, Clone, Copy)]
pub struct First {
    /// Position of `a`.
    pub pos: Vec3,
    /// Velocity of `a`.
    pub vel: Vec3,
    /// Angular velocity of `a` (zero without rotation).
    pub angvel: Vec3,
    /// Radius of `a`.
    pub radius: f64,
}

/// What the blocked kernel reads of one particle, packed in one cache line: position (3), a
/// zero, angular velocity (3, zero without rotation), radius (index [`RAD`]). Gathering one
/// record per lane costs a single load where separate arrays cost seven. The zero makes the
/// first half of the difference of two records the centre vector `x_b − x_a` (and 0), the
/// second half holds the spin and the radius, which the kernel needs per sphere.
pub type Rec = [f64; 8];

/// Index of the radius in a [`Rec`].
pub const RAD: usize = 7;

/// Read-only particle data the kernel needs.
pub struct Kin<'a> {
    /// Positions.
    pub pos: &'a [Vec3],
    /// Velocities.
    pub vel: &'a [Vec3],
    /// Angular velocities (empty without rotation).
    pub angvel: &'a [Vec3],
    /// Radii.
    pub radius: &'a [f64],
    /// The same positions, radii and angular velocities packed per particle for the blocked
    /// kernel ([`Rec`]); the scalar reference law does not read it.
    pub rec: &'a [Rec],
}

/// The vector arithmetic of the law, shared by [`interact`] and the blocked kernel so that
/// both round alike: each product that feeds a sum is fused into it (`f64::mul_add`, one
/// rounding; a hardware FMA on the AVX2 and AVX-512 paths of `saxum_core::simd`, a correctly
/// rounded library call on the baseline path). Dot product `a·b`.
#[inline(always)]
pub(crate) fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[2].mul_add(b[2], a[1].mul_add(b[1], a[0] * b[0]))
}

/// Cross product `a × b` (see [`dot`]).
#[inline(always)]
pub(crate) fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1].mul_add(b[2], -(a[2] * b[1])),
        a[2].mul_add(b[0], -(a[0] * b[2])),
        a[0].mul_add(b[1], -(a[1] * b[0])),
    ]
}

/// `f − a × b`, two fused multiply–adds per component (see [`dot`]).
#[inline(always)]
pub(crate) fn sub_cross(f: [f64; 3], a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[2].mul_add(b[1], (-a[1]).mul_add(b[2], f[0])),
        a[0].mul_add(b[2], (-a[2]).mul_add(b[0], f[1])),
        a[1].mul_add(b[0], (-a[0]).mul_add(b[1], f[2])),
    ]
}

/// `f + s·v` (see [`dot`]).
#[inline(always)]
pub(crate) fn add_scaled(f: [f64; 3], v: [f64; 3], s: f64) -> [f64; 3] {
    [
        v[0].mul_add(s, f[0]),
        v[1].mul_add(s, f[1]),
        v[2].mul_add(s, f[2]),
    ]
}

/// `f − s·v` (see [`dot`]).
#[inline(always)]
pub(crate) fn sub_scaled(f: [f64; 3], v: [f64; 3], s: f64) -> [f64; 3] {
    [
        (-v[0]).mul_add(s, f[0]),
        (-v[1]).mul_add(s, f[1]),
        (-v[2]).mul_add(s, f[2]),
    ]
}

/// `la·a + lb·b` (see [`dot`]).
#[inline(always)]
pub(crate) fn lever_sum(la: f64, a: [f64; 3], lb: f64, b: [f64; 3]) -> [f64; 3] {
    [
        la.mul_add(a[0], lb * b[0]),
        la.mul_add(a[1], lb * b[1]),
        la.mul_add(a[2], lb * b[2]),
    ]
}

/// Plain three-component vector for the scalar law: its temporaries stay in registers
/// (nalgebra's temporaries of the shear update go through the stack with mismatched load and
/// store widths and stall store forwarding: `perf annotate`, docs/validation.md).
#[derive(Clone, Copy)]
struct V3 {
    x: f64,
    y: f64,
    z: f64,
}

impl V3 {
    #[inline(always)]
    fn of(v: &Vec3) -> V3 {
        V3 {
            x: v.x,
            y: v.y,
            z: v.z,
        }
    }
    #[inline(always)]
    fn vec(self) -> Vec3 {
        Vec3::new(self.x, self.y, self.z)
    }
    #[inline(always)]
    fn sub(self, o: V3) -> V3 {
        V3 {
            x: self.x - o.x,
            y: self.y - o.y,
            z: self.z - o.z,
        }
    }
    #[inline(always)]
    fn add(self, o: V3) -> V3 {
        V3 {
            x: self.x + o.x,
            y: self.y + o.y,
            z: self.z + o.z,
        }
    }
    #[inline(always)]
    fn scale(self, s: f64) -> V3 {
        V3 {
            x: self.x * s,
            y: self.y * s,
            z: self.z * s,
        }
    }
    #[inline(always)]
    fn a(self) -> [f64; 3] {
        [self.x, self.y, self.z]
    }
    #[inline(always)]
    fn from(a: [f64; 3]) -> V3 {
        V3 {
            x: a[0],
            y: a[1],
            z: a[2],
        }
    }
    #[inline(always)]
    fn dot(self, o: V3) -> f64 {
        dot(self.a(), o.a())
    }
    #[inline(always)]
    fn cross(self, o: V3) -> V3 {
        V3::from(cross(self.a(), o.a()))
    }
    /// `self − a × b`.
    #[inline(always)]
    fn sub_cross(self, a: V3, b: V3) -> V3 {
        V3::from(sub_cross(self.a(), a.a(), b.a()))
    }
    /// `self − s·v`.
    #[inline(always)]
    fn sub_scaled(self, v: V3, s: f64) -> V3 {
        V3::from(sub_scaled(self.a(), v.a(), s))
    }
    /// `self + s·v`.
    #[inline(always)]
    fn add_scaled(self, v: V3, s: f64) -> V3 {
        V3::from(add_scaled(self.a(), v.a(), s))
    }
}

/// `|v|²` as [`dot`] computes it.
#[inline(always)]
pub(crate) fn norm2(v: &Vec3) -> f64 {
    let a = [v.x, v.y, v.z];
    dot(a, a)
}

/// The centre distance of a pair `d` apart as the law computes it (so that a bond created at
/// this distance starts stress-free, bit for bit).
#[inline(always)]
pub fn distance(d: [f64; 3]) -> f64 {
    dot(d, d).sqrt()
}

/// Tensile break of an intact bond with normal force `f_n` and tensile limit `ft`: `t > 0` and
/// `−F_n > t·A_int` (Yade tests `FnMax > 0 && |D| > FnMax/k_n`).
#[inline(always)]
pub(crate) fn tensile_break(f_n: f64, ft: f64) -> bool {
    (ft > 0.0) & (-f_n > ft)
}

/// Shear break of an intact bond: `|F_s| > lim` (`s2 = |F_s|²`); a negative limit (tension
/// beyond the cohesion) is exceeded by any shear force.
#[inline(always)]
pub(crate) fn shear_break(s2: f64, lim: f64) -> bool {
    (s2 > lim * lim) | (lim < 0.0)
}

/// Yade's factor `α = (R_a + R_b)/D` of the relative translation velocity.
#[inline(always)]
pub(crate) fn shear_alpha(dist: f64, ra: f64, rb: f64) -> f64 {
    (ra + rb) / dist
}

/// The branches `(c_a, c_b)` of the spins in the shear increment ([`ShearIncrement`]): the
/// radii `ra`, `rb` (Yade's default, `ratchet`) or the lever arms `la`, `lb`.
#[inline(always)]
pub(crate) fn shear_branches(ratchet: bool, ra: f64, rb: f64, la: f64, lb: f64) -> (f64, f64) {
    if ratchet {
        (ra, rb)
    } else {
        (la, lb)
    }
}

/// The transition of an interaction that is not an intact bond, at distance `dist` (radius sum
/// `rsum`): its new `D_eq` and friction coefficient. An erased one ([`OPEN`]) is created anew
/// at `D_eq = D` when the spheres touch; a live one is erased when `D > D_eq` (then, when it
/// comes back, it is a contact: `tan φ_res`).
#[inline(always)]
pub(crate) fn next_contact(d_eq: f64, tan: f64, dist: f64, rsum: f64, tan_res: f64) -> (f64, f64) {
    let open = d_eq == OPEN;
    let fresh = open & (dist < rsum);
    let erase = !open & (dist > d_eq);
    let d = if fresh {
        dist
    } else if erase {
        OPEN
    } else {
        d_eq
    };
    (d, if erase { tan_res } else { tan })
}

/// Evaluates one interaction with constants `par` (= [`Law::par`] of its radii); `fa` is the
/// data of its first sphere `it.a` (the rest is read from `k`).
/// `ROT` includes the rotational terms (spin of the shear force, rotation in Δu_s).
#[inline(always)]
pub fn interact<const ROT: bool>(
    it: &mut Inter,
    par: &Par,
    fa: &First,
    k: &Kin,
    law: &Law,
    dt: f64,
) -> Eval {
    let kn = par.kn;
    let b = it.b as usize;
    let (ra, rb) = (fa.radius, k.radius[b]);
    let dvec = V3::of(&k.pos[b]).sub(V3::of(&fa.pos));
    let dist = distance(dvec.a());
    let n = dvec.scale(dist.recip());
    let la = 0.5 * (dist + ra - rb);
    let lb = dist - la;
    // Rotate the stored shear force into the current tangent plane (Yade ScGeom::rotate).
    let mut fs = V3::of(&it.fs);
    let axis = V3::of(&it.nrm).cross(n);
    fs = fs.sub_cross(fs, axis);
    let zero = V3 {
        x: 0.0,
        y: 0.0,
        z: 0.0,
    };
    let (wa, wb) = if ROT {
        (V3::of(&fa.angvel), V3::of(&k.angvel[b]))
    } else {
        (zero, zero)
    };
    if ROT {
        let twist = n.scale(0.5 * dt * n.dot(wa.add(wb)));
        fs = fs.sub_cross(fs, twist);
    }
    fs = fs.sub_scaled(n, fs.dot(n));
    it.nrm = n.vec();
    // Relative velocity of y with respect to x (ShearIncrement), tangential part.
    let ratchet = law.shear == ShearIncrement::AvoidRatcheting;
    let alpha = if ratchet {
        shear_alpha(dist, ra, rb)
    } else {
        1.0
    };
    let (ca, cb) = shear_branches(ratchet, ra, rb, la, lb);
    let mut vrel = V3::of(&k.vel[b]).sub(V3::of(&fa.vel)).scale(alpha);
    if ROT {
        // ω_y × (−c_y n) − ω_x × (c_x n) = −(c_x ω_x + c_y ω_y) × n.
        vrel = vrel.sub_cross(V3::from(lever_sum(ca, wa.a(), cb, wb.a())), n);
    }
    let vt = vrel.sub_scaled(n, vrel.dot(n));
    let ks = law.ratio * kn;
    let mut fs = fs.add_scaled(vt, ks * dt).vec();
    let mut broke = 0;
    let fnrm = if it.state == INTACT {
        let f_n = kn * (it.d_eq - dist);
        if tensile_break(f_n, par.ft) {
            broke = 1;
            it.state = JUST_TENSILE;
            erase(it, &mut fs, law)
        } else {
            let lim = par.fc + f_n * it.tan;
            let s2 = norm2(&fs);
            if shear_break(s2, lim) {
                broke = 1;
                it.state = JUST_SHEAR;
                if f_n < 0.0 {
                    erase(it, &mut fs, law)
                } else {
                    fs *= lim / s2.sqrt();
                    f_n
                }
            } else {
                f_n
            }
        }
    } else {
        let fe = kn * (it.d_eq - dist);
        let fnrm = if fe > 0.0 { fe } else { 0.0 };
        (it.d_eq, it.tan) = next_contact(it.d_eq, it.tan, dist, ra + rb, law.tan_res);
        if fnrm > 0.0 {
            let lim = fnrm * it.tan;
            let s2 = norm2(&fs);
            if s2 > lim * lim {
                if lim > 0.0 {
                    fs *= lim / s2.sqrt();
                } else {
                    fs = Vec3::zeros();
                }
            }
        } else {
            fs = Vec3::zeros();
        }
        fnrm
    };
    it.fs = fs;
    let fsv = V3::of(&fs);
    Eval {
        f: fsv.sub_scaled(n, fnrm).vec(),
        t: n.cross(fsv).vec(),
        la,
        lb,
        broke,
    }
}

/// A bond erased in this step: no force, no shear history, `D_eq =` [`OPEN`], contact
/// friction when it is created anew; returns its normal force (0).
#[cold]
#[inline(never)]
fn erase(it: &mut Inter, fs: &mut Vec3, law: &Law) -> f64 {
    it.d_eq = OPEN;
    it.tan = law.tan_res;
    *fs = Vec3::zeros();
    0.0
}

/// Elastic energy of one interaction from its current geometry and shear force:
/// `F_n²/(2k_n) + |F_s|²/(2k_s)` (J).
pub fn strain_energy(it: &Inter, pos: &[Vec3], radius: &[f64], law: &Law) -> f64 {
    let (a, b) = (it.a as usize, it.b as usize);
    let (ra, rb) = (radius[a], radius[b]);
    let d = pos[b] - pos[a];
    let dist = distance([d.x, d.y, d.z]);
    let kn = law.kn(ra, rb);
    let ks = law.ratio * kn;
    let un = if it.state == INTACT {
        it.d_eq - dist
    } else {
        (it.d_eq - dist).max(0.0)
    };
    let f_n = kn * un;
    f_n * f_n / (2.0 * kn) + it.fs.norm_squared() / (2.0 * ks)
}
