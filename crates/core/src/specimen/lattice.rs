//! Regular lattices for continuum particle specimens: simple cubic and hexagonal close packed
//! (HCP), particle radius = spacing / 2.
//!
//! * Simple cubic: centres at `((i + 0.5) dx, (j + 0.5) dx, (k + 0.5) dx)`.
//! * HCP: triangular layers with nearest-neighbour distance `dx`, rows `dx √3/2`
//!   apart, layers `dx √(2/3)` apart, ABAB stacking (B shifted by
//!   `(dx/2, dx/(2√3))`). Layers are stacked along z for boxes and along the
//!   axis for cylinders; the first sphere touches the lower faces.
//!
//! Only centres whose whole sphere lies inside the shape (to 1e-9 dx) are kept.

use super::{LatticeKind, Shape, Specimen, SpecimenError, Vec3};

pub(crate) fn lattice(
    shape: &Shape,
    kind: LatticeKind,
    dx: f64,
) -> Result<Specimen, SpecimenError> {
    let mut centers = Vec::new();
    each_site(shape, kind, dx, |c| centers.push(c));
    if centers.is_empty() {
        return Err(SpecimenError::Generation(format!(
            "the {kind:?} lattice with spacing {dx} holds no sphere inside the shape"
        )));
    }
    let radii = vec![0.5 * dx; centers.len()];
    Ok(Specimen::new(centers, radii, Some(*shape), Some(dx)))
}

/// Calls `f` with every centre of the lattice whose sphere lies inside the shape, in
/// generation order.
pub(crate) fn each_site(shape: &Shape, kind: LatticeKind, dx: f64, mut f: impl FnMut(Vec3)) {
    let r = 0.5 * dx;
    let tol = 1e-9 * dx;
    let ext = shape.extent();
    let w = match *shape {
        Shape::Box { .. } => 2,
        Shape::Cylinder { axis, .. } => axis,
    };
    let (u, v) = ((w + 1) % 3, (w + 2) % 3);
    let mut push = |cu: f64, cv: f64, cw: f64| {
        let mut c = Vec3::zeros();
        c[u] = cu;
        c[v] = cv;
        c[w] = cw;
        if shape.protrusion(&c, r) <= tol {
            f(c);
        }
    };
    match kind {
        LatticeKind::SimpleCubic => {
            let n = |k: usize| (ext[k] / dx + 1e-9).floor() as usize;
            for k in 0..n(w) {
                for j in 0..n(v) {
                    for i in 0..n(u) {
                        push(
                            (i as f64 + 0.5) * dx,
                            (j as f64 + 0.5) * dx,
                            (k as f64 + 0.5) * dx,
                        );
                    }
                }
            }
        }
        LatticeKind::Hcp => {
            let row = dx * 3f64.sqrt() / 2.0;
            let layer = dx * (2.0f64 / 3.0).sqrt();
            let nu = (ext[u] / dx).ceil() as usize + 1;
            let nv = (ext[v] / row).ceil() as usize + 1;
            let nw = (ext[w] / layer).ceil() as usize + 1;
            for l in 0..nw {
                let (ou, ov) = if l % 2 == 1 {
                    (0.5 * dx, dx / (2.0 * 3f64.sqrt()))
                } else {
                    (0.0, 0.0)
                };
                let cw = r + l as f64 * layer;
                for j in 0..nv {
                    let cv = r + ov + j as f64 * row;
                    let shift = if j % 2 == 1 { 0.5 * dx } else { 0.0 };
                    for i in 0..nu {
                        push(r + ou + shift + i as f64 * dx, cv, cw);
                    }
                }
            }
        }
    }
}
