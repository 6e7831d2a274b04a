//! VTK XML output for ParaView: UnstructuredGrid (`.vtu`) snapshots and PVD time series, and a
//! small reader for the same files.
//!
//! * Particles: one `VTK_VERTEX` (type 1) cell per particle centre; point data `id`, `radius`,
//!   `displacement`, `velocity`, `stress` (9 components, row-major, **compression positive**
//!   rock convention, Pa), `damage`, and any extra scalar or vector fields (e.g. strain).
//! * Bonds: the particle centres as points and one `VTK_LINE` (type 3) cell per bond; cell data
//!   `broken` (UInt8, 0/1) and `mode` (Int8: 0 intact, 1 tensile, 2 shear).
//! * Data are inline, either ASCII or base64 "binary" (VTK's inline binary: a UInt64 byte count
//!   followed by the little-endian values, base64-encoded as one block;
//!   `header_type="UInt64"`), never appended raw data, so files are plain XML.
//! * Every file is written atomically (core [`saxum_core::io::write_atomic`]).
//!
//! Run-folder layout written by [`SnapshotWriter`]: `vtu/particles.pvd`,
//! `vtu/particles_NNNNNNNNN.vtu`, `vtu/bonds.pvd`, `vtu/bonds_NNNNNNNNN.vtu` (NNNNNNNNN = the
//! step, nine digits). Write particle arrays in **original-id order** (see
//! `ParticleSet::to_id_order`) so that frames line up for incremental strain fields; the reader
//! of the report also sorts by `id`.

use base64::Engine;
use quick_xml::events::Event;
use saxum_core::crack::{CrackEvent, CrackMode};
use saxum_core::io::write_atomic;
use saxum_core::solver::Link;
use saxum_core::{Mat3, Vec3};
use std::collections::{BTreeMap, HashMap};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use crate::AnalysisError;

/// Encoding of the inline data arrays.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
pub enum Encoding {
    /// Human-readable numbers.
    Ascii,
    /// Inline base64 binary (smaller, exact).
    #[default]
    Base64,
}

/// One particle snapshot. Empty optional arrays are not written.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ParticleFrame {
    /// Step.
    pub step: u64,
    /// Simulated time (s).
    pub time: f64,
    /// Original particle ids.
    pub id: Vec<u32>,
    /// Centres (m).
    pub pos: Vec<Vec3>,
    /// Radii (m).
    pub radius: Vec<f64>,
    /// Displacements from the reference configuration (m), or empty.
    pub displacement: Vec<Vec3>,
    /// Velocities (m/s), or empty.
    pub velocity: Vec<Vec3>,
    /// Stress tensors, compression positive (Pa), or empty.
    pub stress: Vec<Mat3>,
    /// Damage in [0, 1], or empty.
    pub damage: Vec<f64>,
    /// Extra scalar point fields (name, values).
    pub scalars: Vec<(String, Vec<f64>)>,
    /// Extra vector point fields (name, values).
    pub vectors: Vec<(String, Vec<Vec3>)>,
}

/// One bond snapshot: points and line cells between them.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct BondFrame {
    /// Step.
    pub step: u64,
    /// Simulated time (s).
    pub time: f64,
    /// Points (particle centres, m).
    pub points: Vec<Vec3>,
    /// Lines as indices into `points`.
    pub lines: Vec<[u32; 2]>,
    /// 1 when broken.
    pub broken: Vec<u8>,
    /// 0 intact, 1 tensile, 2 shear (broken bonds without a logged crack: 1).
    pub mode: Vec<i8>,
}

impl BondFrame {
    /// Builds a bond frame from a solver's links (slot indices into `pos`), the original ids
    /// of the slots and the crack log (to tag broken bonds with their mode).
    pub fn from_links(
        step: u64,
        time: f64,
        pos: &[Vec3],
        ids: &[u32],
        links: &[Link],
        cracks: &[CrackEvent],
    ) -> Self {
        let modes: HashMap<(u32, u32), CrackMode> = cracks
            .iter()
            .map(|c| ((c.ids[0].min(c.ids[1]), c.ids[0].max(c.ids[1])), c.mode))
            .collect();
        let mut f = BondFrame {
            step,
            time,
            points: pos.to_vec(),
            ..Default::default()
        };
        for l in links {
            f.lines.push([l.a, l.b]);
            f.broken.push(l.broken as u8);
            let m = if !l.broken {
                0
            } else {
                let (a, b) = (ids[l.a as usize], ids[l.b as usize]);
                match modes.get(&(a.min(b), a.max(b))) {
                    Some(CrackMode::Shear) => 2,
                    _ => 1,
                }
            };
            f.mode.push(m);
        }
        f
    }
}

trait Num: Copy {
    const VTK: &'static str;
    fn put(self, out: &mut Vec<u8>);
    fn txt(self, out: &mut String);
}
macro_rules! num {
    ($t:ty, $n:expr) => {
        impl Num for $t {
            const VTK: &'static str = $n;
            fn put(self, out: &mut Vec<u8>) {
                out.extend_from_slice(&self.to_le_bytes());
            }
            fn txt(self, out: &mut String) {
                let _ = write!(out, "{} ", self);
            }
        }
    };
}
num!(f64, "Float64");
num!(i64, "Int64");
num!(u32, "UInt32");
num!(u8, "UInt8");
num!(i8, "Int8");

fn data_array<T: Num>(out: &mut String, name: &str, ncomp: usize, vals: &[T], enc: Encoding) {
    let fmt = match enc {
        Encoding::Ascii => "ascii",
        Encoding::Base64 => "binary",
    };
    let _ = write!(
        out,
        "        <DataArray type=\"{}\" Name=\"{}\" NumberOfComponents=\"{}\" format=\"{}\">\n          ",
        T::VTK,
        name,
        ncomp,
        fmt
    );
    match enc {
        Encoding::Ascii => {
            for v in vals {
                v.txt(out);
            }
        }
        Encoding::Base64 => {
            let mut bytes = Vec::with_capacity(8 + vals.len() * 8);
            let n = std::mem::size_of_val(vals) as u64;
            bytes.extend_from_slice(&n.to_le_bytes());
            for v in vals {
                v.put(&mut bytes);
            }
            out.push_str(&base64::engine::general_purpose::STANDARD.encode(&bytes));
        }
    }
    out.push_str("\n        </DataArray>\n");
}

fn flat3(v: &[Vec3]) -> Vec<f64> {
    v.iter().flat_map(|p| [p.x, p.y, p.z]).collect()
}

fn header(out: &mut String, np: usize, nc: usize) {
    out.push_str("<?xml version=\"1.0\"?>\n");
    out.push_str(
        "<VTKFile type=\"UnstructuredGrid\" version=\"1.0\" byte_order=\"LittleEndian\" header_type=\"UInt64\">\n",
    );
    let _ = writeln!(
        out,
        "  <UnstructuredGrid>\n    <Piece NumberOfPoints=\"{np}\" NumberOfCells=\"{nc}\">"
    );
}

fn footer(out: &mut String) {
    out.push_str("    </Piece>\n  </UnstructuredGrid>\n</VTKFile>\n");
}

fn points_and_cells(
    out: &mut String,
    pts: &[Vec3],
    conn: &[i64],
    per_cell: usize,
    vtk_type: u8,
    enc: Encoding,
) {
    out.push_str("      <Points>\n");
    data_array(out, "Points", 3, &flat3(pts), enc);
    out.push_str("      </Points>\n      <Cells>\n");
    let nc = conn.len() / per_cell;
    data_array(out, "connectivity", 1, conn, enc);
    let offs: Vec<i64> = (1..=nc).map(|k| (k * per_cell) as i64).collect();
    data_array(out, "offsets", 1, &offs, enc);
    data_array(out, "types", 1, &vec![vtk_type; nc], enc);
    out.push_str("      </Cells>\n");
}

/// The XML text of a particle snapshot.
pub fn particles_vtu(f: &ParticleFrame, enc: Encoding) -> String {
    let n = f.pos.len();
    let mut out = String::with_capacity(n * 200 + 2000);
    header(&mut out, n, n);
    out.push_str("      <PointData Scalars=\"radius\" Vectors=\"displacement\">\n");
    if !f.id.is_empty() {
        data_array(
            &mut out,
            "id",
            1,
            &f.id.iter().map(|&i| i as i64).collect::<Vec<_>>(),
            enc,
        );
    }
    if !f.radius.is_empty() {
        data_array(&mut out, "radius", 1, &f.radius, enc);
    }
    if !f.displacement.is_empty() {
        data_array(&mut out, "displacement", 3, &flat3(&f.displacement), enc);
    }
    if !f.velocity.is_empty() {
        data_array(&mut out, "velocity", 3, &flat3(&f.velocity), enc);
    }
    if !f.stress.is_empty() {
        let s: Vec<f64> = f
            .stress
            .iter()
            .flat_map(|m| (0..3).flat_map(move |r| (0..3).map(move |c| m[(r, c)])))
            .collect();
        data_array(&mut out, "stress", 9, &s, enc);
    }
    if !f.damage.is_empty() {
        data_array(&mut out, "damage", 1, &f.damage, enc);
    }
    for (name, v) in &f.scalars {
        data_array(&mut out, name, 1, v, enc);
    }
    for (name, v) in &f.vectors {
        data_array(&mut out, name, 3, &flat3(v), enc);
    }
    out.push_str("      </PointData>\n");
    let conn: Vec<i64> = (0..n as i64).collect();
    points_and_cells(&mut out, &f.pos, &conn, 1, 1, enc);
    footer(&mut out);
    out
}

/// The XML text of a bond snapshot.
pub fn bonds_vtu(f: &BondFrame, enc: Encoding) -> String {
    let nc = f.lines.len();
    let mut out = String::with_capacity(nc * 40 + f.points.len() * 60 + 2000);
    header(&mut out, f.points.len(), nc);
    out.push_str("      <CellData Scalars=\"broken\">\n");
    if f.broken.len() == nc {
        data_array(&mut out, "broken", 1, &f.broken, enc);
    }
    if f.mode.len() == nc {
        data_array(&mut out, "mode", 1, &f.mode, enc);
    }
    out.push_str("      </CellData>\n");
    let conn: Vec<i64> = f
        .lines
        .iter()
        .flat_map(|l| [l[0] as i64, l[1] as i64])
        .collect();
    points_and_cells(&mut out, &f.points, &conn, 2, 3, enc);
    footer(&mut out);
    out
}

/// Writes a particle snapshot atomically.
pub fn write_particles_vtu(
    path: &Path,
    f: &ParticleFrame,
    enc: Encoding,
) -> Result<(), AnalysisError> {
    write_atomic(path, particles_vtu(f, enc).as_bytes()).map_err(|e| AnalysisError::io(path, e))
}

/// Writes a bond snapshot atomically.
pub fn write_bonds_vtu(path: &Path, f: &BondFrame, enc: Encoding) -> Result<(), AnalysisError> {
    write_atomic(path, bonds_vtu(f, enc).as_bytes()).map_err(|e| AnalysisError::io(path, e))
}

/// One entry of a PVD collection.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct PvdEntry {
    /// Time value shown by ParaView (s).
    pub time: f64,
    /// File name, relative to the PVD's folder.
    pub file: String,
}

/// Writes a PVD collection atomically.
pub fn write_pvd(path: &Path, entries: &[PvdEntry]) -> Result<(), AnalysisError> {
    let mut s = String::from(
        "<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"0.1\" byte_order=\"LittleEndian\">\n  <Collection>\n",
    );
    for e in entries {
        let _ = writeln!(
            s,
            "    <DataSet timestep=\"{:e}\" group=\"\" part=\"0\" file=\"{}\"/>",
            e.time, e.file
        );
    }
    s.push_str("  </Collection>\n</VTKFile>\n");
    write_atomic(path, s.as_bytes()).map_err(|e| AnalysisError::io(path, e))
}

/// Writes the snapshots of a run into `RUN/vtu/` and keeps both PVD files current (rewritten
/// atomically after every frame, so a killed run leaves a valid series).
///
/// Serialised for checkpoints with its encoding and the frames listed so far; the folder is
/// not (a restored writer is placed with [`SnapshotWriter::in_run_dir`]).
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct SnapshotWriter {
    #[serde(skip)]
    dir: PathBuf,
    encoding: Encoding,
    particles: Vec<PvdEntry>,
    bonds: Vec<PvdEntry>,
}

impl SnapshotWriter {
    /// A writer for `run_dir/vtu/`, base64 encoding.
    pub fn new(run_dir: &Path) -> Self {
        SnapshotWriter {
            dir: run_dir.join("vtu"),
            encoding: Encoding::Base64,
            particles: Vec::new(),
            bonds: Vec::new(),
        }
    }

    /// Sets the encoding.
    pub fn with_encoding(mut self, enc: Encoding) -> Self {
        self.encoding = enc;
        self
    }

    /// The same writer (encoding, frames listed so far) writing into `run_dir/vtu/`.
    pub fn in_run_dir(mut self, run_dir: &Path) -> Self {
        self.dir = run_dir.join("vtu");
        self
    }

    /// The output folder (`run_dir/vtu`).
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// Writes one frame (particles, and bonds if given) and updates the PVD files.
    pub fn write(
        &mut self,
        particles: &ParticleFrame,
        bonds: Option<&BondFrame>,
    ) -> Result<(), AnalysisError> {
        let name = format!("particles_{:09}.vtu", particles.step);
        write_particles_vtu(&self.dir.join(&name), particles, self.encoding)?;
        self.particles.retain(|e| e.file != name);
        self.particles.push(PvdEntry {
            time: particles.time,
            file: name,
        });
        write_pvd(&self.dir.join("particles.pvd"), &self.particles)?;
        if let Some(b) = bonds {
            let name = format!("bonds_{:09}.vtu", b.step);
            write_bonds_vtu(&self.dir.join(&name), b, self.encoding)?;
            self.bonds.retain(|e| e.file != name);
            self.bonds.push(PvdEntry {
                time: b.time,
                file: name,
            });
            write_pvd(&self.dir.join("bonds.pvd"), &self.bonds)?;
        }
        Ok(())
    }
}

/// A data array read back: components and values (as f64).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Array {
    /// Number of components.
    pub components: usize,
    /// Values, component-interleaved.
    pub values: Vec<f64>,
}

/// A `.vtu` file read back.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct VtuData {
    /// NumberOfPoints of the piece.
    pub n_points: usize,
    /// NumberOfCells of the piece.
    pub n_cells: usize,
    /// Point coordinates.
    pub points: Vec<Vec3>,
    /// Point data by name.
    pub point_data: BTreeMap<String, Array>,
    /// Cell data by name.
    pub cell_data: BTreeMap<String, Array>,
    /// Cell arrays: connectivity, offsets, types.
    pub cells: BTreeMap<String, Array>,
}

fn decode(text: &str, ty: &str, ascii: bool) -> Result<Vec<f64>, String> {
    if ascii {
        return text
            .split_ascii_whitespace()
            .map(|t| t.parse::<f64>().map_err(|_| format!("bad number `{t}`")))
            .collect();
    }
    let clean: String = text.chars().filter(|c| !c.is_ascii_whitespace()).collect();
    let bytes = base64::engine::general_purpose::STANDARD
        .decode(clean.as_bytes())
        .map_err(|e| format!("base64: {e}"))?;
    if bytes.len() < 8 {
        return Err("binary array shorter than its header".into());
    }
    let n = u64::from_le_bytes(bytes[..8].try_into().unwrap()) as usize;
    let data = &bytes[8..];
    if data.len() < n {
        return Err(format!(
            "binary array holds {} bytes, header says {n}",
            data.len()
        ));
    }
    let data = &data[..n];
    macro_rules! conv {
        ($t:ty) => {{
            let w = std::mem::size_of::<$t>();
            Ok(data
                .chunks_exact(w)
                .map(|c| <$t>::from_le_bytes(c.try_into().unwrap()) as f64)
                .collect())
        }};
    }
    match ty {
        "Float64" => conv!(f64),
        "Float32" => conv!(f32),
        "Int64" => conv!(i64),
        "UInt64" => conv!(u64),
        "Int32" => conv!(i32),
        "UInt32" => conv!(u32),
        "Int8" => conv!(i8),
        "UInt8" => conv!(u8),
        t => Err(format!("unsupported type {t}")),
    }
}

/// Parses the text of a `.vtu` written by this module (or any inline ASCII/base64 VTU with a
/// UInt64 header).
pub fn parse_vtu(text: &str) -> Result<VtuData, String> {
    let mut r = quick_xml::Reader::from_str(text);
    let mut out = VtuData::default();
    let mut section = String::new();
    let mut cur: Option<(String, String, usize, bool)> = None;
    let mut buf = String::new();
    let mut saw_grid = false;
    loop {
        match r
            .read_event()
            .map_err(|e| format!("XML error at {}: {e}", r.buffer_position()))?
        {
            Event::Start(e) | Event::Empty(e) => {
                let tag = String::from_utf8_lossy(e.name().as_ref()).into_owned();
                let mut attrs = HashMap::new();
                for a in e.attributes() {
                    let a = a.map_err(|e| format!("attribute: {e}"))?;
                    attrs.insert(
                        String::from_utf8_lossy(a.key.as_ref()).into_owned(),
                        a.unescape_value().map_err(|e| e.to_string())?.into_owned(),
                    );
                }
                match tag.as_str() {
                    "VTKFile" => {
                        if attrs.get("type").map(String::as_str) != Some("UnstructuredGrid") {
                            return Err("not a VTK UnstructuredGrid file".into());
                        }
                        if attrs.get("header_type").is_some_and(|h| h != "UInt64") {
                            return Err("only header_type UInt64 is supported".into());
                        }
                        saw_grid = true;
                    }
                    "Piece" => {
                        let g = |k: &str| -> Result<usize, String> {
                            attrs
                                .get(k)
                                .ok_or(format!("Piece without {k}"))?
                                .parse()
                                .map_err(|_| format!("bad {k}"))
                        };
                        out.n_points = g("NumberOfPoints")?;
                        out.n_cells = g("NumberOfCells")?;
                    }
                    "PointData" | "CellData" | "Points" | "Cells" => section = tag,
                    "DataArray" => {
                        let name = attrs.get("Name").cloned().unwrap_or_default();
                        let ty = attrs.get("type").cloned().ok_or("DataArray without type")?;
                        let nc = attrs
                            .get("NumberOfComponents")
                            .map(|s| s.parse().unwrap_or(1))
                            .unwrap_or(1);
                        let fmt = attrs
                            .get("format")
                            .cloned()
                            .unwrap_or_else(|| "ascii".into());
                        if fmt == "appended" {
                            return Err("appended data is not supported".into());
                        }
                        cur = Some((name, ty, nc, fmt == "ascii"));
                        buf.clear();
                    }
                    _ => {}
                }
            }
            Event::Text(t) if cur.is_some() => buf.push_str(&String::from_utf8_lossy(&t)),
            Event::End(e) => {
                let tag = String::from_utf8_lossy(e.name().as_ref()).into_owned();
                if tag == "DataArray" {
                    if let Some((name, ty, nc, ascii)) = cur.take() {
                        let values =
                            decode(&buf, &ty, ascii).map_err(|e| format!("array {name}: {e}"))?;
                        let arr = Array {
                            components: nc,
                            values,
                        };
                        match section.as_str() {
                            "Points" => {
                                out.points = arr
                                    .values
                                    .chunks_exact(3)
                                    .map(|c| Vec3::new(c[0], c[1], c[2]))
                                    .collect()
                            }
                            "Cells" => {
                                out.cells.insert(name, arr);
                            }
                            "CellData" => {
                                out.cell_data.insert(name, arr);
                            }
                            _ => {
                                out.point_data.insert(name, arr);
                            }
                        }
                    }
                } else if tag == section {
                    section.clear();
                }
            }
            Event::Eof => break,
            _ => {}
        }
    }
    if !saw_grid {
        return Err("no VTKFile element".into());
    }
    if out.points.len() != out.n_points {
        return Err(format!(
            "{} points read, NumberOfPoints = {}",
            out.points.len(),
            out.n_points
        ));
    }
    for (name, a) in out.point_data.iter() {
        if a.values.len() != a.components * out.n_points {
            return Err(format!(
                "point array {name}: {} values for {} points",
                a.values.len(),
                out.n_points
            ));
        }
    }
    for (name, a) in out.cell_data.iter() {
        if a.values.len() != a.components * out.n_cells {
            return Err(format!(
                "cell array {name}: {} values for {} cells",
                a.values.len(),
                out.n_cells
            ));
        }
    }
    Ok(out)
}

/// Reads a `.vtu` file.
pub fn read_vtu(path: &Path) -> Result<VtuData, AnalysisError> {
    let text = std::fs::read_to_string(path).map_err(|e| AnalysisError::io(path, e))?;
    parse_vtu(&text).map_err(|m| AnalysisError::parse(path, m))
}

/// Reads a PVD collection: entries in file order, `file` relative to the PVD's folder.
pub fn read_pvd(path: &Path) -> Result<Vec<PvdEntry>, AnalysisError> {
    let text = std::fs::read_to_string(path).map_err(|e| AnalysisError::io(path, e))?;
    let mut r = quick_xml::Reader::from_str(&text);
    let mut v = Vec::new();
    loop {
        match r
            .read_event()
            .map_err(|e| AnalysisError::parse(path, e.to_string()))?
        {
            Event::Start(e) | Event::Empty(e) if e.name().as_ref() == b"DataSet" => {
                let mut time = 0.0;
                let mut file = String::new();
                for a in e.attributes().flatten() {
                    let val = a
                        .unescape_value()
                        .map(|s| s.into_owned())
                        .unwrap_or_default();
                    match a.key.as_ref() {
                        b"timestep" => time = val.parse().unwrap_or(0.0),
                        b"file" => file = val,
                        _ => {}
                    }
                }
                v.push(PvdEntry { time, file });
            }
            Event::Eof => break,
            _ => {}
        }
    }
    Ok(v)
}

impl VtuData {
    /// The `id` point array as u32 (index order when absent).
    pub fn ids(&self) -> Vec<u32> {
        match self.point_data.get("id") {
            Some(a) => a.values.iter().map(|&x| x as u32).collect(),
            None => (0..self.n_points as u32).collect(),
        }
    }

    /// A scalar point array by name.
    pub fn scalar(&self, name: &str) -> Option<&[f64]> {
        self.point_data
            .get(name)
            .filter(|a| a.components == 1)
            .map(|a| a.values.as_slice())
    }
}

/// Step encoded in a snapshot file name `..._NNNNNNNNN.vtu`, if any.
pub fn step_of_file(name: &str) -> Option<u64> {
    let stem = name.strip_suffix(".vtu")?;
    stem.rsplit('_').next()?.parse().ok()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn frame(n: usize) -> ParticleFrame {
        let mut f = ParticleFrame {
            step: 120_000,
            time: 0.25,
            ..Default::default()
        };
        for i in 0..n {
            let x = i as f64;
            f.id.push((n - i) as u32);
            f.pos
                .push(Vec3::new(0.01 * x, 0.02 * x.sin(), 1.0 / (1.0 + x)));
            f.radius.push(0.01 + 1e-4 * x);
            f.displacement.push(Vec3::new(1e-6 * x, -2e-6, 3e-7 * x));
            f.velocity.push(Vec3::new(0.1, 0.2 * x, -0.3));
            f.stress
                .push(Mat3::new(1e6, 2e5, 3e5, 2e5, 5e6 + x, 1e4, 3e5, 1e4, -1e5));
            f.damage.push((x / n as f64).min(1.0));
        }
        f.scalars
            .push(("eps_dev".into(), (0..n).map(|i| i as f64 * 1e-3).collect()));
        f
    }

    #[test]
    fn write_read_round_trip_both_encodings() {
        let dir = std::env::temp_dir().join(format!("saxum-vtu-{}", std::process::id()));
        let f = frame(57);
        for enc in [Encoding::Ascii, Encoding::Base64] {
            let p = dir.join(format!("p_{enc:?}.vtu"));
            write_particles_vtu(&p, &f, enc).unwrap();
            let text = std::fs::read_to_string(&p).unwrap();
            assert!(text.starts_with("<?xml version=\"1.0\"?>\n<VTKFile type=\"UnstructuredGrid\""));
            assert!(text.contains("NumberOfPoints=\"57\""));
            let d = read_vtu(&p).unwrap();
            assert_eq!(d.n_points, 57);
            assert_eq!(d.n_cells, 57);
            assert_eq!(d.ids(), f.id);
            for (a, b) in d.points.iter().zip(&f.pos) {
                assert!((a - b).norm() <= 1e-15 * b.norm().max(1.0));
            }
            let s = &d.point_data["stress"];
            assert_eq!(s.components, 9);
            assert_eq!(s.values[1], 2e5);
            assert_eq!(s.values[9 * 3 + 4], 5e6 + 3.0);
            assert_eq!(d.scalar("damage").unwrap(), &f.damage[..]);
            assert_eq!(d.scalar("radius").unwrap(), &f.radius[..]);
            assert_eq!(d.scalar("eps_dev").unwrap(), &f.scalars[0].1[..]);
            assert_eq!(d.point_data["velocity"].values[3 * 5 + 1], 0.2 * 5.0);
            assert_eq!(d.cells["types"].values, vec![1.0; 57]);
        }
        // Bonds.
        let links = vec![
            Link {
                a: 0,
                b: 1,
                broken: false,
            },
            Link {
                a: 1,
                b: 2,
                broken: true,
            },
            Link {
                a: 2,
                b: 3,
                broken: true,
            },
        ];
        let ids = vec![10, 11, 12, 13];
        let crack = CrackEvent {
            step: 1,
            time: 0.0,
            pos: [0.0; 3],
            mode: CrackMode::Shear,
            normal: [1.0, 0.0, 0.0],
            area: 1.0,
            ids: [13, 12],
        };
        let pts: Vec<Vec3> = (0..4).map(|k| Vec3::new(k as f64, 0.0, 0.0)).collect();
        let b = BondFrame::from_links(5, 0.5, &pts, &ids, &links, &[crack]);
        assert_eq!(b.mode, vec![0, 1, 2]);
        let mut w = SnapshotWriter::new(&dir.join("run"));
        w.write(&f, Some(&b)).unwrap();
        let mut f2 = f.clone();
        f2.step = 130_000;
        f2.time = 0.5;
        w.write(&f2, None).unwrap();
        let pvd = read_pvd(&dir.join("run/vtu/particles.pvd")).unwrap();
        assert_eq!(pvd.len(), 2);
        assert_eq!(pvd[1].file, "particles_000130000.vtu");
        assert_eq!(step_of_file(&pvd[1].file), Some(130_000));
        let bd = read_vtu(&dir.join("run/vtu/bonds_000000005.vtu")).unwrap();
        assert_eq!(bd.n_points, 4);
        assert_eq!(bd.n_cells, 3);
        assert_eq!(bd.cell_data["mode"].values, vec![0.0, 1.0, 2.0]);
        assert_eq!(bd.cell_data["broken"].values, vec![0.0, 1.0, 1.0]);
        assert_eq!(
            bd.cells["connectivity"].values,
            vec![0.0, 1.0, 1.0, 2.0, 2.0, 3.0]
        );
        assert_eq!(bd.cells["types"].values, vec![3.0; 3]);
        assert_eq!(read_pvd(&dir.join("run/vtu/bonds.pvd")).unwrap().len(), 1);
        // Malformed input is an error, not a panic.
        assert!(parse_vtu("<VTKFile type=\"PolyData\"></VTKFile>").is_err());
        assert!(parse_vtu("<VTKFile type=\"UnstructuredGrid\"><Piece NumberOfPoints=\"2\" NumberOfCells=\"0\"></Piece></VTKFile>").is_err());
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
