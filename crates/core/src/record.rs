//! The run record: one row of `curve.csv` per output step, and the crack log `cracks.csv`.
//!
//! All values are in rock-mechanics convention: **compression positive** stresses (Pa) and
//! **shortening positive** strains. Index 1 is the σ1 (loading) axis, 2 and 3 the lateral axes
//! as the loading defines them (`axes`). Wall columns are per coordinate axis x, y, z, low and
//! high face: position (m) and compressive normal load (N). Areas are the current
//! cross-sections normal to σ1, σ2, σ3 (m²), computed from the wall positions.
//!
//! The energy columns (J) close the balance
//!
//! `work + body_work = (kinetic + strain_energy − E0) + dissipated + artificial_stress +
//! energy_error`,
//!
//! `dissipated = damped + friction + fracture + viscosity`, with E0 the kinetic plus strain
//! energy of the first row: `work` is the work of the walls and grips
//! ([`crate::energy::BoundaryWork`]), `body_work` that of gravity and body forces,
//! `artificial_stress` the work done against GPD's artificial-stress pair forces (not a
//! dissipation: it can be negative), and each term is accounted by the solver where it
//! arises ([`crate::Energies`]), so `energy_error` measures the solver's energy error
//! (tolerance in docs/validation.md). `artificial_stress` is the last column, after
//! `energy_error`, so that the earlier columns keep their positions.

use crate::crack::{CrackEvent, CrackMode};
use serde::{Deserialize, Serialize};
use std::io::Write;

/// One row of `curve.csv`.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct CurveRow {
    /// Step.
    pub step: u64,
    /// Simulated time (s).
    pub time: f64,
    /// ε1, ε2, ε3 (shortening positive).
    pub eps: [f64; 3],
    /// Volumetric strain ε1 + ε2 + ε3 (compaction positive).
    pub eps_v: f64,
    /// σ1, σ2, σ3 (Pa, compression positive): stresses on the σ1, σ2, σ3 axes.
    pub sig: [f64; 3],
    /// Tensile (mode I) cracks so far.
    pub cracks_tensile: u64,
    /// Shear (mode II) cracks so far.
    pub cracks_shear: u64,
    /// Kinetic energy (J).
    pub kinetic: f64,
    /// Stored strain energy (J).
    pub strain_energy: f64,
    /// Wall positions, [x_low, x_high, y_low, y_high, z_low, z_high] (m; NaN if absent).
    pub wall_pos: [f64; 6],
    /// Wall compressive normal loads, same order (N; NaN if absent).
    pub wall_force: [f64; 6],
    /// Current cross-sections normal to σ1, σ2, σ3 (m²).
    pub area: [f64; 3],
    /// Coordinate axes of σ1, σ2, σ3 (0 = x, 1 = y, 2 = z).
    pub axes: [usize; 3],
    /// Loading phase code (0 = consolidation / stress path, 1 = axial loading).
    pub phase: u8,
    /// Work done by the walls and grips so far (J).
    pub work: f64,
    /// Work done by body forces (gravity, body force) so far (J).
    pub body_work: f64,
    /// Dissipated energy so far, the sum of the four kinds below (J).
    pub dissipated: f64,
    /// Energy removed by damping (J).
    pub damped: f64,
    /// Energy dissipated by frictional slip (J).
    pub friction: f64,
    /// Elastic energy released by bond breakage or damage (J).
    pub fracture: f64,
    /// Energy dissipated by artificial viscosity (J).
    pub viscosity: f64,
    /// Balance error
    /// `work + body_work − (kinetic + strain_energy − E0 + dissipated + artificial_stress)` (J).
    pub energy_error: f64,
    /// Work done by the particles against the artificial-stress pair forces (J; GPD's
    /// `ArtificialStress`, 0 without it).
    pub artificial_stress: f64,
}

const HEADER: &str = "step,time,eps1,eps2,eps3,eps_v,sig1,sig2,sig3,cracks_tensile,cracks_shear,\
kinetic,strain_energy,wall_x_lo,wall_x_hi,wall_y_lo,wall_y_hi,wall_z_lo,wall_z_hi,\
force_x_lo,force_x_hi,force_y_lo,force_y_hi,force_z_lo,force_z_hi,area1,area2,area3,\
axis1,axis2,axis3,phase,work,body_work,dissipated,damped,friction,fracture,viscosity,\
energy_error,artificial_stress";

/// Columns of a `curve.csv` without the energy columns (read as such, with the energy
/// columns 0).
const COLUMNS_BASE: usize = 32;
/// Columns of a `curve.csv` with the energy columns up to `energy_error` and without
/// `artificial_stress` (read as such, with `artificial_stress` 0).
const COLUMNS_NO_AS: usize = 40;
/// Columns of `curve.csv`.
const COLUMNS: usize = 41;

impl CurveRow {
    /// The CSV header line (no newline).
    pub fn header() -> &'static str {
        HEADER
    }

    /// Appends this row as a CSV line.
    pub fn write_csv(&self, out: &mut impl Write) -> std::io::Result<()> {
        write!(out, "{},{:e}", self.step, self.time)?;
        for x in self.eps {
            write!(out, ",{:e}", x)?;
        }
        write!(out, ",{:e}", self.eps_v)?;
        for x in self.sig {
            write!(out, ",{:e}", x)?;
        }
        write!(
            out,
            ",{},{},{:e},{:e}",
            self.cracks_tensile, self.cracks_shear, self.kinetic, self.strain_energy
        )?;
        for x in self
            .wall_pos
            .iter()
            .chain(&self.wall_force)
            .chain(&self.area)
        {
            write!(out, ",{:e}", x)?;
        }
        write!(
            out,
            ",{},{},{},{}",
            self.axes[0], self.axes[1], self.axes[2], self.phase
        )?;
        for x in self.energy_columns() {
            write!(out, ",{:e}", x)?;
        }
        writeln!(out)
    }

    fn energy_columns(&self) -> [f64; COLUMNS - COLUMNS_BASE] {
        [
            self.work,
            self.body_work,
            self.dissipated,
            self.damped,
            self.friction,
            self.fracture,
            self.viscosity,
            self.energy_error,
            self.artificial_stress,
        ]
    }

    /// Parses one CSV line written by [`write_csv`](Self::write_csv).
    pub fn parse_csv(line: &str) -> Result<CurveRow, String> {
        let f: Vec<&str> = line.trim().split(',').collect();
        if ![COLUMNS, COLUMNS_NO_AS, COLUMNS_BASE].contains(&f.len()) {
            return Err(format!(
                "expected {COLUMNS} (or {COLUMNS_NO_AS}, {COLUMNS_BASE}) columns, found {}",
                f.len()
            ));
        }
        let num = |k: usize| -> Result<f64, String> {
            f[k].trim()
                .parse::<f64>()
                .map_err(|_| format!("column {} is not a number: `{}`", k + 1, f[k]))
        };
        let int = |k: usize| -> Result<u64, String> {
            f[k].trim()
                .parse::<u64>()
                .map_err(|_| format!("column {} is not an integer: `{}`", k + 1, f[k]))
        };
        let mut r = CurveRow {
            step: int(0)?,
            time: num(1)?,
            ..Default::default()
        };
        for k in 0..3 {
            r.eps[k] = num(2 + k)?;
            r.sig[k] = num(6 + k)?;
            r.area[k] = num(25 + k)?;
            r.axes[k] = int(28 + k)? as usize;
        }
        r.eps_v = num(5)?;
        r.cracks_tensile = int(9)?;
        r.cracks_shear = int(10)?;
        r.kinetic = num(11)?;
        r.strain_energy = num(12)?;
        for k in 0..6 {
            r.wall_pos[k] = num(13 + k)?;
            r.wall_force[k] = num(19 + k)?;
        }
        r.phase = int(31)? as u8;
        if f.len() >= COLUMNS_NO_AS {
            let e: Vec<f64> = (COLUMNS_BASE..f.len()).map(num).collect::<Result<_, _>>()?;
            [
                r.work,
                r.body_work,
                r.dissipated,
                r.damped,
                r.friction,
                r.fracture,
                r.viscosity,
                r.energy_error,
            ] = [e[0], e[1], e[2], e[3], e[4], e[5], e[6], e[7]];
            r.artificial_stress = e.get(8).copied().unwrap_or(0.0);
        }
        Ok(r)
    }

    /// Fills the energy columns from the solver's account `e`, the work of the walls and
    /// grips `work` and the initial kinetic plus strain energy `e0` (J).
    pub fn set_energies(&mut self, e: &crate::Energies, work: f64, e0: f64) {
        self.kinetic = e.kinetic;
        self.strain_energy = e.strain;
        self.work = work;
        self.body_work = e.body_work;
        self.damped = e.damped;
        self.friction = e.friction;
        self.fracture = e.fracture;
        self.viscosity = e.viscosity;
        self.artificial_stress = e.artificial_stress;
        self.dissipated = e.dissipated();
        self.energy_error = work + e.body_work - (e.kinetic + e.strain - e0 + e.accounted());
    }

    /// Deviatoric stress σ1 − σ3 (Pa).
    pub fn deviatoric(&self) -> f64 {
        self.sig[0] - self.sig[2]
    }
}

/// Reads a whole `curve.csv`.
pub fn read_curve(text: &str) -> Result<Vec<CurveRow>, String> {
    let mut rows = Vec::new();
    for (k, line) in text.lines().enumerate() {
        if k == 0 || line.trim().is_empty() {
            continue;
        }
        rows.push(CurveRow::parse_csv(line).map_err(|e| format!("line {}: {e}", k + 1))?);
    }
    Ok(rows)
}

/// Writes a whole `curve.csv` into a byte buffer.
pub fn curve_csv(rows: &[CurveRow]) -> Vec<u8> {
    let mut out = Vec::with_capacity(rows.len() * 400 + 400);
    let _ = writeln!(out, "{HEADER}");
    for r in rows {
        let _ = r.write_csv(&mut out);
    }
    out
}

/// Header of `cracks.csv`.
pub const CRACK_HEADER: &str = "step,time,x,y,z,mode,nx,ny,nz,area,id_a,id_b";

/// Writes the crack log as CSV (mode is `tensile` or `shear`).
pub fn cracks_csv(events: &[CrackEvent]) -> Vec<u8> {
    let mut out = Vec::with_capacity(events.len() * 120 + 64);
    let _ = writeln!(out, "{CRACK_HEADER}");
    for e in events {
        let mode = match e.mode {
            CrackMode::Tensile => "tensile",
            CrackMode::Shear => "shear",
        };
        let _ = writeln!(
            out,
            "{},{:e},{:e},{:e},{:e},{},{:e},{:e},{:e},{:e},{},{}",
            e.step,
            e.time,
            e.pos[0],
            e.pos[1],
            e.pos[2],
            mode,
            e.normal[0],
            e.normal[1],
            e.normal[2],
            e.area,
            e.ids[0],
            e.ids[1]
        );
    }
    out
}

/// Reads `cracks.csv`.
pub fn read_cracks(text: &str) -> Result<Vec<CrackEvent>, String> {
    let mut v = Vec::new();
    for (k, line) in text.lines().enumerate() {
        if k == 0 || line.trim().is_empty() {
            continue;
        }
        let f: Vec<&str> = line.trim().split(',').collect();
        let bad = |what: &str| format!("line {}: {what}", k + 1);
        if f.len() != 12 {
            return Err(bad(&format!("expected 12 columns, found {}", f.len())));
        }
        let n = |i: usize| f[i].parse::<f64>().map_err(|_| bad("not a number"));
        let mode = match f[5] {
            "tensile" => CrackMode::Tensile,
            "shear" => CrackMode::Shear,
            m => return Err(bad(&format!("unknown mode `{m}`"))),
        };
        v.push(CrackEvent {
            step: f[0].parse().map_err(|_| bad("bad step"))?,
            time: n(1)?,
            pos: [n(2)?, n(3)?, n(4)?],
            mode,
            normal: [n(6)?, n(7)?, n(8)?],
            area: n(9)?,
            ids: [
                f[10].parse().map_err(|_| bad("bad id"))?,
                f[11].parse().map_err(|_| bad("bad id"))?,
            ],
        });
    }
    Ok(v)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn curve_round_trip() {
        let r = CurveRow {
            step: 12,
            time: 1.5e-3,
            eps: [1e-3, -2e-4, -3e-4],
            eps_v: 5e-4,
            sig: [8.6e7, 1e5, 1e5],
            cracks_tensile: 4,
            cracks_shear: 1,
            kinetic: 0.25,
            strain_energy: 12.0,
            wall_pos: [0.0, 1.0, 0.0, 2.0, f64::NAN, f64::NAN],
            wall_force: [1.0, 2.0, 3.0, 4.0, f64::NAN, f64::NAN],
            area: [1.0, 2.0, 2.0],
            axes: [1, 0, 2],
            phase: 1,
            work: 20.0,
            body_work: -0.5,
            dissipated: 7.0,
            damped: 4.0,
            friction: 1.5,
            fracture: 1.0,
            viscosity: 0.5,
            energy_error: 0.25,
            artificial_stress: -0.125,
        };
        let text = String::from_utf8(curve_csv(&[r, r])).unwrap();
        assert_eq!(text.lines().nth(1).unwrap().split(',').count(), COLUMNS);
        let back = read_curve(&text).unwrap();
        assert_eq!(back.len(), 2);
        assert_eq!(back[0].energy_columns(), r.energy_columns());
        // A curve written without the energy columns still reads.
        let old: String = text
            .lines()
            .map(|l| {
                l.split(',')
                    .take(COLUMNS_BASE)
                    .collect::<Vec<_>>()
                    .join(",")
                    + "\n"
            })
            .collect();
        let back = read_curve(&old).unwrap();
        assert_eq!(back[1].sig, r.sig);
        // A curve written without the artificial_stress column reads with it 0.
        let no_as: String = text
            .lines()
            .map(|l| l.rsplit_once(',').unwrap().0.to_string() + "\n")
            .collect();
        let back_no_as = read_curve(&no_as).unwrap();
        assert_eq!(back_no_as[1].energy_error, r.energy_error);
        assert_eq!(back_no_as[1].artificial_stress, 0.0);
        assert_eq!(back[1].work, 0.0);
        assert_eq!(back[0].sig, r.sig);
        assert_eq!(back[0].axes, r.axes);
        assert!(back[0].wall_pos[4].is_nan());
        assert!(read_curve("h\n1,2,3\n").unwrap_err().contains("line 2"));
    }

    #[test]
    fn cracks_round_trip() {
        let e = CrackEvent {
            step: 3,
            time: 0.1,
            pos: [0.1, 0.2, 0.3],
            mode: CrackMode::Shear,
            normal: [0.0, 1.0, 0.0],
            area: 1e-3,
            ids: [5, 9],
        };
        let text = String::from_utf8(cracks_csv(&[e])).unwrap();
        assert_eq!(read_cracks(&text).unwrap(), vec![e]);
    }
}
