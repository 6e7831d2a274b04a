//! A mock material for testing the controller without a particle solver: a homogeneous,
//! linear-elastic box whose six faces are massive and touch the walls through penalty springs.
//!
//! It is **not** a physical model of rock; it is small and honest enough to exercise what the
//! controller relies on: wall forces and contact stiffnesses written with the solvers' sign
//! conventions (see the crate docs), Poisson coupling between the axes, compliance of the
//! wall contacts in series with the body, and inertia plus light damping of the faces, so that
//! the wall force answers a wall displacement with a delay and the servo's stability matters.
//!
//! State: the positions of the low and high face on each axis. Strains ε_k = (L0_k − L_k)/L0_k
//! (shortening positive, L_k the face separation), stresses σ_k = λ·tr ε + 2μ·ε_k (compression
//! positive). Face k (area A_k, product of the other two face separations) feels the body
//! pushing outwards with σ_k·A_k, the wall contact k_c·overlap pushing inwards (compression
//! only) and viscous damping; faces have mass `face_mass` and are integrated with symplectic
//! Euler.

use saxum_core::{Boundary, Side, Vec3};

/// The elastic box (see the module docs).
#[derive(Debug, Clone)]
pub struct ElasticBox {
    /// Young's modulus (Pa).
    pub young: f64,
    /// Poisson's ratio.
    pub poisson: f64,
    /// Initial face separations (m).
    pub l0: Vec3,
    /// Face positions, `[axis][0 = low, 1 = high]` (m).
    pub face: [[f64; 2]; 3],
    /// Face velocities (m/s), same layout.
    pub vel: [[f64; 2]; 3],
    /// Mass of each face (kg).
    pub face_mass: f64,
    /// Viscous damping coefficient of each face (N·s/m).
    pub damping: f64,
    /// Stiffness of a face–wall contact (N/m).
    pub contact_k: f64,
}

impl ElasticBox {
    /// A stress-free box filling `[lo, hi]`, with face damping `zeta` as a fraction of the
    /// critical damping of the stiffest face (contact plus body).
    pub fn new(
        lo: Vec3,
        hi: Vec3,
        young: f64,
        poisson: f64,
        contact_k: f64,
        face_mass: f64,
        zeta: f64,
    ) -> Self {
        let mut b = ElasticBox {
            young,
            poisson,
            l0: hi - lo,
            face: [[lo[0], hi[0]], [lo[1], hi[1]], [lo[2], hi[2]]],
            vel: [[0.0; 2]; 3],
            face_mass,
            damping: 0.0,
            contact_k,
        };
        b.damping = 2.0 * zeta * (b.max_face_stiffness() * face_mass).sqrt();
        b
    }

    /// P-wave (constrained) modulus λ + 2μ (Pa).
    pub fn p_modulus(&self) -> f64 {
        let (e, n) = (self.young, self.poisson);
        e * (1.0 - n) / ((1.0 + n) * (1.0 - 2.0 * n))
    }

    fn lame(&self) -> (f64, f64) {
        let (e, n) = (self.young, self.poisson);
        (e * n / ((1.0 + n) * (1.0 - 2.0 * n)), e / (2.0 * (1.0 + n)))
    }

    /// Largest stiffness of a face: contact plus body (N/m).
    pub fn max_face_stiffness(&self) -> f64 {
        let m = self.p_modulus();
        (0..3)
            .map(|k| self.contact_k + m * self.area(k) / self.l0[k])
            .fold(0.0, f64::max)
    }

    /// Critical time step of the face oscillators (s).
    pub fn critical_dt(&self) -> f64 {
        2.0 * (self.face_mass / self.max_face_stiffness()).sqrt()
    }

    /// Current face separation of axis `k` (m).
    pub fn length(&self, k: usize) -> f64 {
        self.face[k][1] - self.face[k][0]
    }

    /// Current cross-section normal to axis `k` (m²).
    pub fn area(&self, k: usize) -> f64 {
        let [a, b] = match k {
            0 => [1, 2],
            1 => [0, 2],
            _ => [0, 1],
        };
        self.length(a) * self.length(b)
    }

    /// Body strains (shortening positive).
    pub fn strain(&self) -> [f64; 3] {
        std::array::from_fn(|k| (self.l0[k] - self.length(k)) / self.l0[k])
    }

    /// Body stresses (Pa, compression positive).
    pub fn stress(&self) -> [f64; 3] {
        let e = self.strain();
        let (l, m) = self.lame();
        let tr = e[0] + e[1] + e[2];
        std::array::from_fn(|k| l * tr + 2.0 * m * e[k])
    }

    /// One step of `dt` against the walls in `b`: writes wall forces, stiffnesses and contact
    /// counts with the solvers' conventions, then moves the faces.
    pub fn step(&mut self, dt: f64, b: &mut Boundary) {
        b.clear_measurements();
        let sig = self.stress();
        let mut contact = [[0.0f64; 2]; 3];
        for w in b.walls.iter_mut().filter(|w| w.active) {
            let k = w.axis;
            let (s, overlap) = match w.side {
                Side::Low => (0, w.pos - self.face[k][0]),
                Side::High => (1, self.face[k][1] - w.pos),
            };
            if overlap > 0.0 {
                let f = self.contact_k * overlap;
                contact[k][s] = f;
                // Force by the specimen on the wall: pushes the low wall to −axis, the high
                // wall to +axis.
                w.force[k] += -w.sign() * f;
                w.stiffness += self.contact_k;
                w.contacts += 1;
            }
        }
        for k in 0..3 {
            let body = sig[k] * self.area(k);
            // Outward normal of the low face is −axis, of the high face +axis.
            let f_lo = -body + contact[k][0] - self.damping * self.vel[k][0];
            let f_hi = body - contact[k][1] - self.damping * self.vel[k][1];
            self.vel[k][0] += f_lo / self.face_mass * dt;
            self.vel[k][1] += f_hi / self.face_mass * dt;
            self.face[k][0] += self.vel[k][0] * dt;
            self.face[k][1] += self.vel[k][1] * dt;
        }
    }
}
