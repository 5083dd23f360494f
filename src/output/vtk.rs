//! ParaView files: particles as VTK XML PolyData (`.vtp`), gas fields on the grid as
//! VTK XML RectilinearGrid (`.vtr`), and `.pvd` collections that list a series of
//! them by time so ParaView opens a whole run at once.
//!
//! The XML is written here (VTK file format version 1.0). Data arrays are inline
//! base64 binary (`format="binary"`, `header_type="UInt64"`, little-endian), so a reader
//! gets back the exact `f64` bits, NaN and infinities included (VTK's ASCII parser
//! reads `-inf` as `+inf`, which is why these files are not ASCII). Each file goes through
//! [`write_atomic`], so a run killed at any moment leaves no half-written file.
//!
//! Why no VTK crate: `vtkio` 0.7 exists only as a release candidate and brings
//! serde, quick-xml and three compression libraries for what is here a few
//! `format!` calls; the two flat layouts below need no general VTK model.
//!
//! The pipe lies in the `x-y` plane: `x` across (walls at `0` and `W`), `y` along the
//! pipe (up), `z = 0`.

use std::fmt::Write as _;
use std::io;
use std::path::Path;

use serde::{Deserialize, Serialize};

use super::write_atomic;
use crate::grid::Grid;
use crate::grid3d::Grid3;

/// The particles of one moment, one entry per particle in every slice. The slice
/// lies in the `x-y` plane: `z = 0`, `v_z = 0`, and the spin is about `z`.
#[derive(Debug, Clone, Copy)]
pub struct ParticleFrame<'a> {
    /// Centres x, y \[m\].
    pub x: &'a [f64],
    pub y: &'a [f64],
    /// Velocities v_x, v_y [m/s].
    pub vx: &'a [f64],
    pub vy: &'a [f64],
    /// Angular velocity about z, omega_z [rad/s].
    pub omega: &'a [f64],
    /// Diameters d_p \[m\].
    pub diameter: &'a [f64],
    /// Permanent ids.
    pub id: &'a [u64],
}

/// Writes the particles at one moment as a VTK XML PolyData file.
///
/// Points are the particle centres `(x, y, 0)`; each point is also one vertex cell,
/// so ParaView draws it (a "Point Gaussian" representation scaled by `diameter`
/// shows the discs). Point data: `velocity` (3 components, `v_z = 0`) [m/s],
/// `angular_velocity` (3 components, `(0, 0, omega)`) [rad/s], `diameter` \[m\] and
/// `id` (Int64).
///
/// All slices must have the same length (one entry per particle); otherwise an
/// [`io::ErrorKind::InvalidInput`] error names the slice that differs.
pub fn write_particles_vtp(path: &Path, frame: &ParticleFrame<'_>) -> io::Result<()> {
    let ParticleFrame {
        x,
        y,
        vx,
        vy,
        omega,
        diameter,
        id,
    } = *frame;
    let n = x.len();
    check_length("y", y.len(), n)?;
    check_length("vx", vx.len(), n)?;
    check_length("vy", vy.len(), n)?;
    check_length("omega", omega.len(), n)?;
    check_length("diameter", diameter.len(), n)?;
    check_length("id", id.len(), n)?;

    let points = interleave3(x, y);
    let velocity = interleave3(vx, vy);
    let spin = omega.iter().flat_map(|&w| [0.0, 0.0, w]);
    write_points_vtp(path, n, points, velocity, spin, diameter, id)
}

/// The spheres of a 3-D pipe at one moment, one entry per sphere in every slice.
#[derive(Debug, Clone, Copy)]
pub struct SphereFrame<'a> {
    /// Centres `[x, y, z]` \[m\] (y along the pipe).
    pub position: &'a [[f64; 3]],
    /// Velocities [m/s].
    pub velocity: &'a [[f64; 3]],
    /// Angular velocities [rad/s].
    pub spin: &'a [[f64; 3]],
    /// Diameters d_p \[m\].
    pub diameter: &'a [f64],
    /// Permanent ids.
    pub id: &'a [u64],
}

/// Writes 3-D spheres as [`write_particles_vtp`] writes the slice's particles, with
/// their 3-D positions, velocities and spins.
pub fn write_spheres_vtp(path: &Path, frame: &SphereFrame<'_>) -> io::Result<()> {
    let n = frame.position.len();
    check_length("velocity", frame.velocity.len(), n)?;
    check_length("spin", frame.spin.len(), n)?;
    check_length("diameter", frame.diameter.len(), n)?;
    check_length("id", frame.id.len(), n)?;
    write_points_vtp(
        path,
        n,
        frame.position.iter().flatten().copied(),
        frame.velocity.iter().flatten().copied(),
        frame.spin.iter().flatten().copied(),
        frame.diameter,
        frame.id,
    )
}

/// The positions and velocities of the spheres of one frame, read back.
#[derive(Debug, Clone, PartialEq)]
pub struct SpheresRead {
    /// Centres \[m\].
    pub position: Vec<[f64; 3]>,
    /// Velocities [m/s].
    pub velocity: Vec<[f64; 3]>,
}

/// Reads the centres and velocities back from a file [`write_spheres_vtp`] wrote
/// (inline binary `Float64` arrays; not a general VTK reader).
pub fn read_spheres_vtp(path: &Path) -> io::Result<SpheresRead> {
    let text = std::fs::read_to_string(path)?;
    let bad = |what: &str| {
        io::Error::new(
            io::ErrorKind::InvalidData,
            format!("{}: {what}", path.display()),
        )
    };
    let triples = |name: &str| -> io::Result<Vec<[f64; 3]>> {
        let tag = format!("Name=\"{name}\" NumberOfComponents=\"3\" format=\"binary\">");
        let start = text
            .find(&tag)
            .ok_or_else(|| bad(&format!("no array {name}")))?
            + tag.len();
        let code = text[start..].split_whitespace().next().unwrap_or("");
        let bytes = base64_decode(code).map_err(|e| bad(&format!("array {name}: {e}")))?;
        let (head, values) = bytes
            .split_at_checked(8)
            .ok_or_else(|| bad("short array"))?;
        let length = u64::from_le_bytes(head.try_into().expect("eight bytes")) as usize;
        if length != values.len() || !length.is_multiple_of(24) {
            return Err(bad(&format!("array {name}: {length} bytes declared")));
        }
        Ok(values
            .chunks_exact(24)
            .map(|c| {
                let at = |k: usize| f64::from_le_bytes(c[8 * k..8 * k + 8].try_into().expect("8"));
                [at(0), at(1), at(2)]
            })
            .collect())
    };
    let position = triples("points")?;
    let velocity = triples("velocity")?;
    if position.len() != velocity.len() {
        return Err(bad("points and velocities differ in number"));
    }
    Ok(SpheresRead { position, velocity })
}

/// The `(time, file)` entries of a `.pvd` file [`PvdCollection::write`] wrote, the file
/// names relative to its folder.
pub fn read_pvd(path: &Path) -> io::Result<PvdCollection> {
    let text = std::fs::read_to_string(path)?;
    let mut collection = PvdCollection::new();
    for line in text.lines().filter(|l| l.contains("<DataSet ")) {
        let attribute = |name: &str| {
            let key = format!("{name}=\"");
            let start = line.find(&key)? + key.len();
            let end = line[start..].find('"')? + start;
            Some(line[start..end].to_string())
        };
        let entry = attribute("timestep")
            .and_then(|t| t.parse::<f64>().ok())
            .zip(attribute("file").map(|f| unescape_attribute(&f)));
        let (time, file) = entry.ok_or_else(|| {
            io::Error::new(
                io::ErrorKind::InvalidData,
                format!("{}: cannot read the entry {line:?}", path.display()),
            )
        })?;
        collection.add(time, file);
    }
    Ok(collection)
}

/// The PolyData file of `n` points: coordinates, velocity and angular velocity as
/// flat `x, y, z` streams, diameter and id per point.
fn write_points_vtp(
    path: &Path,
    n: usize,
    points: impl Iterator<Item = f64>,
    velocity: impl Iterator<Item = f64>,
    spin: impl Iterator<Item = f64>,
    diameter: &[f64],
    id: &[u64],
) -> io::Result<()> {
    let mut xml = header("PolyData");
    let _ = writeln!(xml, "  <PolyData>");
    let _ = writeln!(
        xml,
        "    <Piece NumberOfPoints=\"{n}\" NumberOfVerts=\"{n}\" NumberOfLines=\"0\" \
         NumberOfStrips=\"0\" NumberOfPolys=\"0\">"
    );
    let _ = writeln!(
        xml,
        "      <PointData Scalars=\"diameter\" Vectors=\"velocity\">"
    );
    float_array(&mut xml, "velocity", 3, velocity);
    float_array(&mut xml, "angular_velocity", 3, spin);
    float_array(&mut xml, "diameter", 1, diameter.iter().copied());
    int_array(&mut xml, "id", id.iter().map(|&k| k as i64));
    let _ = writeln!(xml, "      </PointData>");
    let _ = writeln!(xml, "      <Points>");
    float_array(&mut xml, "points", 3, points);
    let _ = writeln!(xml, "      </Points>");
    let _ = writeln!(xml, "      <Verts>");
    int_array(&mut xml, "connectivity", (0..n).map(|k| k as i64));
    int_array(&mut xml, "offsets", (1..=n).map(|k| k as i64));
    let _ = writeln!(xml, "      </Verts>");
    let _ = writeln!(xml, "    </Piece>");
    let _ = writeln!(xml, "  </PolyData>");
    let _ = writeln!(xml, "</VTKFile>");
    write_atomic(path, xml.as_bytes())
}

/// The gas fields of one moment, each where it lives on the staggered grid
/// (see [`crate::grid`]).
#[derive(Debug, Clone, Copy)]
pub struct GasFields<'a> {
    /// Voidage eps \[-\] at cell centres, `nx * ny`.
    pub voidage: &'a [f64],
    /// Horizontal gas velocity u [m/s] on the x-faces, `(nx + 1) * ny`.
    pub u: &'a [f64],
    /// Axial gas velocity v [m/s] on the y-faces, `nx * ny`.
    pub v: &'a [f64],
    /// Pressure p \[Pa\] at cell centres, `nx * ny`.
    pub pressure: &'a [f64],
    /// Horizontal momentum source S_p,x [N/m^3] on the x-faces, `(nx + 1) * ny`.
    pub source_x: &'a [f64],
    /// Axial momentum source S_p,y [N/m^3] on the y-faces, `nx * ny`.
    pub source_y: &'a [f64],
}

/// Writes the gas fields as a VTK XML RectilinearGrid of the `nx x ny` cells
/// (node coordinates `x_i = i dx`, `y_j = j dy`, `z = 0`).
///
/// Cell data: `eps` \[-\], `gas_velocity` (3 components, `w = 0`) [m/s], `pressure`
/// \[Pa\] and `S_p` (2 components) [N/m^3]. Face values are brought to cell centres by
/// averaging the two faces of the cell: `u` west and east, `v` south and north
/// (periodic: the north face of the top row is y-face 0), likewise `S_p`.
///
/// A slice of the wrong length gives an [`io::ErrorKind::InvalidInput`] error that
/// names the field and the length expected.
pub fn write_gas_vtr(path: &Path, grid: &Grid, fields: &GasFields) -> io::Result<()> {
    check_length("voidage", fields.voidage.len(), grid.cell_count())?;
    check_length("u", fields.u.len(), grid.x_face_count())?;
    check_length("v", fields.v.len(), grid.y_face_count())?;
    check_length("pressure", fields.pressure.len(), grid.cell_count())?;
    check_length("source_x", fields.source_x.len(), grid.x_face_count())?;
    check_length("source_y", fields.source_y.len(), grid.y_face_count())?;

    let (u, v) = to_cell_centres(grid, fields.u, fields.v);
    let (source_x, source_y) = to_cell_centres(grid, fields.source_x, fields.source_y);
    let nodes = [
        (0..=grid.nx).map(|i| i as f64 * grid.dx).collect(),
        (0..=grid.ny).map(|j| j as f64 * grid.dy).collect(),
        vec![0.0],
    ];
    write_rectilinear_grid(path, nodes, |xml| {
        float_array(xml, "eps", 1, fields.voidage.iter().copied());
        float_array(xml, "gas_velocity", 3, interleave3(&u, &v));
        float_array(xml, "pressure", 1, fields.pressure.iter().copied());
        float_array(xml, "S_p", 2, interleave2(&source_x, &source_y));
    })
}

/// A RectilinearGrid file of the cells between `nodes` (x, y, z), its cell data
/// written by `cell_data` (`eps` the scalars, `gas_velocity` the vectors).
fn write_rectilinear_grid(
    path: &Path,
    nodes: [Vec<f64>; 3],
    cell_data: impl FnOnce(&mut String),
) -> io::Result<()> {
    let cells = |k: usize| nodes[k].len().saturating_sub(1);
    let extent = format!("0 {} 0 {} 0 {}", cells(0), cells(1), cells(2));
    let mut xml = header("RectilinearGrid");
    let _ = writeln!(xml, "  <RectilinearGrid WholeExtent=\"{extent}\">");
    let _ = writeln!(xml, "    <Piece Extent=\"{extent}\">");
    let _ = writeln!(
        xml,
        "      <CellData Scalars=\"eps\" Vectors=\"gas_velocity\">"
    );
    cell_data(&mut xml);
    let _ = writeln!(xml, "      </CellData>");
    let _ = writeln!(xml, "      <Coordinates>");
    for (name, values) in ["x", "y", "z"].into_iter().zip(&nodes) {
        float_array(&mut xml, name, 1, values.iter().copied());
    }
    let _ = writeln!(xml, "      </Coordinates>");
    let _ = writeln!(xml, "    </Piece>");
    let _ = writeln!(xml, "  </RectilinearGrid>");
    let _ = writeln!(xml, "</VTKFile>");
    write_atomic(path, xml.as_bytes())
}

/// The 3-D gas of one moment, each field where it lives on [`Grid3`]'s staggered grid.
#[derive(Debug, Clone, Copy)]
pub struct GasFields3<'a> {
    /// Voidage eps \[-\] at the cells, `nx * nz * ny`.
    pub voidage: &'a [f64],
    /// Velocity across u [m/s] on the x-faces, w on the z-faces, the axial v on the
    /// y-faces.
    pub u: &'a [f64],
    pub w: &'a [f64],
    pub v: &'a [f64],
    /// Periodic pressure p' \[Pa\] at the cells.
    pub pressure: &'a [f64],
}

/// Writes the 3-D gas as a VTK XML RectilinearGrid of the `nx x ny x nz` cells in the
/// spheres' coordinates (`x` and `z` across, `y` along the axis; nodes `i dx`, `j dy`,
/// `k dz`), cell data: `eps`, `gas_velocity` (each component the mean of the cell's
/// two faces; the axial one periodic), `pressure` (`p'`) and `open_fraction`, the
/// cell's open part (1 inside, between 0 and 1 in a cut cell of the round wall, 0
/// blocked: a threshold on it shows the pipe).
pub fn write_gas3_vtr(path: &Path, grid: &Grid3, fields: &GasFields3) -> io::Result<()> {
    check_length("voidage", fields.voidage.len(), grid.cell_count())?;
    check_length("u", fields.u.len(), grid.x_face_count())?;
    check_length("w", fields.w.len(), grid.z_face_count())?;
    check_length("v", fields.v.len(), grid.y_face_count())?;
    check_length("pressure", fields.pressure.len(), grid.cell_count())?;
    // VTK's cell order: x fastest, then y, then z.
    let order: Vec<(usize, usize, usize)> = (0..grid.nz)
        .flat_map(|k| (0..grid.ny).flat_map(move |j| (0..grid.nx).map(move |i| (i, k, j))))
        .collect();
    let velocity = order.iter().flat_map(|&(i, k, j)| {
        let u = 0.5 * (fields.u[grid.x_face(i, k, j)] + fields.u[grid.x_face(i + 1, k, j)]);
        let north = grid.y_face(i, k, grid.north(j));
        let v = 0.5 * (fields.v[grid.y_face(i, k, j)] + fields.v[north]);
        let w = 0.5 * (fields.w[grid.z_face(i, k, j)] + fields.w[grid.z_face(i, k + 1, j)]);
        [u, v, w]
    });
    let at_cells = |values: &[f64]| -> Vec<f64> {
        order
            .iter()
            .map(|&(i, k, j)| values[grid.cell(i, k, j)])
            .collect()
    };
    let nodes = [
        (0..=grid.nx).map(|i| i as f64 * grid.dx).collect(),
        (0..=grid.ny).map(|j| j as f64 * grid.dy).collect(),
        (0..=grid.nz).map(|k| k as f64 * grid.dz).collect(),
    ];
    write_rectilinear_grid(path, nodes, |xml| {
        float_array(xml, "eps", 1, at_cells(fields.voidage).into_iter());
        float_array(xml, "gas_velocity", 3, velocity);
        float_array(xml, "pressure", 1, at_cells(fields.pressure).into_iter());
        let open = order.iter().map(|&(i, k, _)| grid.open_area_fraction(i, k));
        float_array(xml, "open_fraction", 1, open);
    })
}

/// One entry of a `.pvd` collection.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PvdEntry {
    /// Simulated time t \[s\].
    pub time: f64,
    /// The data file, relative to the folder of the `.pvd`.
    pub file: String,
}

/// A `.pvd` collection: a time series of VTK files that ParaView opens as one.
///
/// Call [`PvdCollection::write`] after each [`PvdCollection::add`]: the whole file is
/// rewritten atomically, so it always lists exactly the files written so far. It is
/// serde-serialisable so a checkpoint can carry it and a resumed run go on appending.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct PvdCollection {
    /// The entries in the order added.
    pub entries: Vec<PvdEntry>,
}

impl PvdCollection {
    /// An empty collection.
    pub fn new() -> Self {
        Self::default()
    }

    /// Adds the file `relative_file` (relative to the `.pvd`'s folder) at time `time` \[s\].
    pub fn add(&mut self, time: f64, relative_file: impl Into<String>) {
        self.entries.push(PvdEntry {
            time,
            file: relative_file.into(),
        });
    }

    /// Writes the collection to `path` (atomically).
    pub fn write(&self, path: &Path) -> io::Result<()> {
        let mut xml = String::from("<?xml version=\"1.0\"?>\n");
        let _ = writeln!(
            xml,
            "<VTKFile type=\"Collection\" version=\"0.1\" byte_order=\"LittleEndian\">"
        );
        let _ = writeln!(xml, "  <Collection>");
        for entry in &self.entries {
            let _ = writeln!(
                xml,
                "    <DataSet timestep=\"{}\" group=\"\" part=\"0\" file=\"{}\"/>",
                number(entry.time),
                escape_attribute(&entry.file)
            );
        }
        let _ = writeln!(xml, "  </Collection>");
        let _ = writeln!(xml, "</VTKFile>");
        write_atomic(path, xml.as_bytes())
    }
}

/// Averages face values to cell centres: `u` west/east, `v` south/north (periodic).
fn to_cell_centres(grid: &Grid, x_faces: &[f64], y_faces: &[f64]) -> (Vec<f64>, Vec<f64>) {
    let mut east_west = Vec::with_capacity(grid.cell_count());
    let mut south_north = Vec::with_capacity(grid.cell_count());
    for j in 0..grid.ny {
        for i in 0..grid.nx {
            let west = x_faces[grid.x_face(i, j)];
            let east = x_faces[grid.x_face(i + 1, j)];
            let south = y_faces[grid.y_face(i, j)];
            let north = y_faces[grid.y_face(i, grid.north(j))];
            east_west.push(0.5 * (west + east));
            south_north.push(0.5 * (south + north));
        }
    }
    (east_west, south_north)
}

fn check_length(name: &str, actual: usize, expected: usize) -> io::Result<()> {
    if actual == expected {
        Ok(())
    } else {
        Err(io::Error::new(
            io::ErrorKind::InvalidInput,
            format!("{name} has {actual} values, expected {expected}"),
        ))
    }
}

fn header(kind: &str) -> String {
    format!(
        "<?xml version=\"1.0\"?>\n<VTKFile type=\"{kind}\" version=\"1.0\" \
         byte_order=\"LittleEndian\" header_type=\"UInt64\">\n"
    )
}

/// `(a_k, b_k, 0)` triples.
fn interleave3<'a>(a: &'a [f64], b: &'a [f64]) -> impl Iterator<Item = f64> + 'a {
    a.iter().zip(b).flat_map(|(&p, &q)| [p, q, 0.0])
}

/// `(a_k, b_k)` pairs.
fn interleave2<'a>(a: &'a [f64], b: &'a [f64]) -> impl Iterator<Item = f64> + 'a {
    a.iter().zip(b).flat_map(|(&p, &q)| [p, q])
}

/// A `Float64` data array of `components` values per tuple.
fn float_array(xml: &mut String, name: &str, components: usize, values: impl Iterator<Item = f64>) {
    let bytes: Vec<u8> = values.flat_map(f64::to_le_bytes).collect();
    binary_array(xml, "Float64", name, components, &bytes);
}

/// An `Int64` data array.
fn int_array(xml: &mut String, name: &str, values: impl Iterator<Item = i64>) {
    let bytes: Vec<u8> = values.flat_map(i64::to_le_bytes).collect();
    binary_array(xml, "Int64", name, 1, &bytes);
}

/// An inline binary data array: base64 of the byte count (`UInt64`, little-endian)
/// followed by the little-endian values, encoded as one stream (VTK's layout for
/// uncompressed inline data with `header_type="UInt64"`).
fn binary_array(xml: &mut String, kind: &str, name: &str, components: usize, bytes: &[u8]) {
    let _ = writeln!(
        xml,
        "        <DataArray type=\"{kind}\" Name=\"{name}\" NumberOfComponents=\"{components}\" \
         format=\"binary\">"
    );
    let mut stream = (bytes.len() as u64).to_le_bytes().to_vec();
    stream.extend_from_slice(bytes);
    xml.push_str("          ");
    base64_encode(&stream, xml);
    xml.push('\n');
    let _ = writeln!(xml, "        </DataArray>");
}

/// Standard base64 (RFC 4648, with `=` padding), appended to `out`.
fn base64_encode(bytes: &[u8], out: &mut String) {
    use base64::Engine as _;
    base64::engine::general_purpose::STANDARD.encode_string(bytes, out);
}

fn base64_decode(code: &str) -> Result<Vec<u8>, base64::DecodeError> {
    use base64::Engine as _;
    base64::engine::general_purpose::STANDARD.decode(code)
}

fn unescape_attribute(text: &str) -> String {
    text.replace("&quot;", "\"")
        .replace("&apos;", "'")
        .replace("&lt;", "<")
        .replace("&gt;", ">")
        .replace("&amp;", "&")
}

/// Shortest round-trip text of `x` for the `.pvd` time stamps.
fn number(x: f64) -> String {
    format!("{x:e}")
}

fn escape_attribute(text: &str) -> String {
    let mut escaped = String::with_capacity(text.len());
    for c in text.chars() {
        match c {
            '&' => escaped.push_str("&amp;"),
            '<' => escaped.push_str("&lt;"),
            '>' => escaped.push_str("&gt;"),
            '"' => escaped.push_str("&quot;"),
            '\'' => escaped.push_str("&apos;"),
            _ => escaped.push(c),
        }
    }
    escaped
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn base64_matches_rfc_4648_test_vectors() {
        // RFC 4648 section 10.
        for (text, code) in [
            ("", ""),
            ("f", "Zg=="),
            ("fo", "Zm8="),
            ("foo", "Zm9v"),
            ("foob", "Zm9vYg=="),
            ("fooba", "Zm9vYmE="),
            ("foobar", "Zm9vYmFy"),
        ] {
            let mut out = String::new();
            base64_encode(text.as_bytes(), &mut out);
            assert_eq!(out, code, "{text}");
        }
    }

    #[test]
    fn collection_survives_a_checkpoint_round_trip() {
        let mut collection = PvdCollection::new();
        collection.add(0.1, "particles_000001.vtp");
        collection.add(1.0 / 3.0, "particles_000002.vtp");
        let text = serde_json::to_string(&collection).unwrap();
        let back: PvdCollection = serde_json::from_str(&text).unwrap();
        assert_eq!(back, collection);
        assert_eq!(back.entries[1].time.to_bits(), (1.0_f64 / 3.0).to_bits());
    }

    #[test]
    fn time_stamps_round_trip_and_file_names_are_escaped() {
        for x in [0.1, 1.0 / 3.0, 2.5e-7, 12.0] {
            assert_eq!(number(x).parse::<f64>().unwrap(), x);
        }
        assert_eq!(escape_attribute("a&b\"<c>"), "a&amp;b&quot;&lt;c&gt;");
    }
}
