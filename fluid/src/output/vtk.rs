//! VTK XML writers: `.vti` image data (one grid level's fields), `.vtp` poly data (the plate's
//! triangle mesh with per-node arrays) and `.pvd` collections (time series of either).
//!
//! Arrays are written as raw appended binary (little-endian, `UInt64` size headers), the most
//! compact form ParaView reads without decompression. Every file is written to a temporary
//! name beside the target and renamed when complete, so a crash never leaves a truncated file
//! under the final name.

use std::fs::File;
use std::io::{self, BufWriter, Write};
use std::path::{Path, PathBuf};

/// The numbers of one array, borrowed from the solver's storage.
#[derive(Debug, Clone, Copy)]
pub enum ArrayData<'a> {
    /// 32-bit floats.
    F32(&'a [f32]),
    /// 64-bit floats.
    F64(&'a [f64]),
}

impl ArrayData<'_> {
    fn len(&self) -> usize {
        match self {
            ArrayData::F32(d) => d.len(),
            ArrayData::F64(d) => d.len(),
        }
    }

    fn vtk_type(&self) -> &'static str {
        match self {
            ArrayData::F32(_) => "Float32",
            ArrayData::F64(_) => "Float64",
        }
    }

    fn byte_len(&self) -> usize {
        match self {
            ArrayData::F32(d) => 4 * d.len(),
            ArrayData::F64(d) => 8 * d.len(),
        }
    }

    fn write_le(&self, out: &mut impl Write) -> io::Result<()> {
        match self {
            ArrayData::F32(d) => d.iter().try_for_each(|v| out.write_all(&v.to_le_bytes())),
            ArrayData::F64(d) => d.iter().try_for_each(|v| out.write_all(&v.to_le_bytes())),
        }
    }
}

/// A named point array with 1 (scalar) or 3 (vector, interleaved xyz) components per point.
#[derive(Debug, Clone, Copy)]
pub struct DataArray<'a> {
    /// Name shown in ParaView, e.g. `velocity`.
    pub name: &'a str,
    /// Components per point: 1 or 3.
    pub components: usize,
    /// The values, point-major (x fastest for image data).
    pub data: ArrayData<'a>,
}

/// A uniform grid of points (VTK `ImageData`); point `(i, j, k)` sits at
/// `origin + spacing * (i, j, k)` and arrays are ordered with `i` fastest.
#[derive(Debug, Clone)]
pub struct ImageData<'a> {
    /// Number of points along x, y, z.
    pub dims: [usize; 3],
    /// Position of point (0, 0, 0).
    pub origin: [f64; 3],
    /// Distance between neighbouring points (Δx = 2 on the coarse level, 1 on the fine).
    pub spacing: f64,
    /// Point arrays.
    pub arrays: Vec<DataArray<'a>>,
}

/// A triangle mesh (VTK `PolyData`) with point arrays.
#[derive(Debug, Clone)]
pub struct PolyData<'a> {
    /// Point positions.
    pub points: &'a [[f64; 3]],
    /// Triangles as indices into `points`.
    pub triangles: &'a [[u32; 3]],
    /// Point arrays (one tuple per point).
    pub arrays: Vec<DataArray<'a>>,
}

/// Errors of the VTK writers, naming the file.
#[derive(Debug, thiserror::Error)]
pub enum VtkWriteError {
    /// The file could not be written.
    #[error("{path}: cannot write VTK file: {source}")]
    Io { path: PathBuf, source: io::Error },
    /// An array's length does not match the number of points.
    #[error("{path}: array `{name}` has {len} values, expected {expected}")]
    BadArray {
        path: PathBuf,
        name: String,
        len: usize,
        expected: usize,
    },
    /// A triangle refers to a point that does not exist.
    #[error("{path}: triangle {index} refers to point {point}, but there are {points} points")]
    BadTriangle {
        path: PathBuf,
        index: usize,
        point: u32,
        points: usize,
    },
}

/// Writes `image` to `path` (conventionally `*.vti`).
pub fn write_vti(path: &Path, image: &ImageData) -> Result<(), VtkWriteError> {
    let points = image.dims.iter().product::<usize>();
    check_arrays(path, &image.arrays, points)?;
    let extent = format!(
        "0 {} 0 {} 0 {}",
        image.dims[0].saturating_sub(1),
        image.dims[1].saturating_sub(1),
        image.dims[2].saturating_sub(1)
    );
    let [ox, oy, oz] = image.origin;
    let h = image.spacing;
    let mut appended = AppendedBlock::default();
    let mut xml = String::new();
    xml.push_str(
        "<?xml version=\"1.0\"?>\n<VTKFile type=\"ImageData\" version=\"1.0\" \
         byte_order=\"LittleEndian\" header_type=\"UInt64\">\n",
    );
    xml.push_str(&format!(
        "  <ImageData WholeExtent=\"{extent}\" Origin=\"{ox} {oy} {oz}\" Spacing=\"{h} {h} {h}\">\n"
    ));
    xml.push_str(&format!(
        "    <Piece Extent=\"{extent}\">\n      <PointData>\n"
    ));
    for a in &image.arrays {
        xml.push_str(&appended.declare(a));
    }
    xml.push_str("      </PointData>\n    </Piece>\n  </ImageData>\n");
    let arrays: Vec<ArrayData> = image.arrays.iter().map(|a| a.data).collect();
    write_file(path, &xml, &arrays)
}

/// Writes `mesh` to `path` (conventionally `*.vtp`).
pub fn write_vtp(path: &Path, mesh: &PolyData) -> Result<(), VtkWriteError> {
    let n = mesh.points.len();
    check_arrays(path, &mesh.arrays, n)?;
    for (index, t) in mesh.triangles.iter().enumerate() {
        if let Some(&point) = t.iter().find(|&&p| p as usize >= n) {
            return Err(VtkWriteError::BadTriangle {
                path: path.to_path_buf(),
                index,
                point,
                points: n,
            });
        }
    }
    let coords: Vec<f64> = mesh.points.iter().flatten().copied().collect();
    let conn: Vec<i64> = mesh
        .triangles
        .iter()
        .flatten()
        .map(|&p| i64::from(p))
        .collect();
    let offsets: Vec<i64> = (1..=mesh.triangles.len() as i64).map(|k| 3 * k).collect();

    let mut appended = AppendedBlock::default();
    let mut xml = String::new();
    xml.push_str(
        "<?xml version=\"1.0\"?>\n<VTKFile type=\"PolyData\" version=\"1.0\" \
         byte_order=\"LittleEndian\" header_type=\"UInt64\">\n  <PolyData>\n",
    );
    xml.push_str(&format!(
        "    <Piece NumberOfPoints=\"{n}\" NumberOfPolys=\"{}\">\n",
        mesh.triangles.len()
    ));
    xml.push_str("      <PointData>\n");
    for a in &mesh.arrays {
        xml.push_str(&appended.declare(a));
    }
    xml.push_str("      </PointData>\n      <Points>\n");
    xml.push_str(&appended.declare(&DataArray {
        name: "Points",
        components: 3,
        data: ArrayData::F64(&coords),
    }));
    xml.push_str("      </Points>\n      <Polys>\n");
    xml.push_str(&appended.declare_raw("connectivity", "Int64", 1, 8 * conn.len()));
    xml.push_str(&appended.declare_raw("offsets", "Int64", 1, 8 * offsets.len()));
    xml.push_str("      </Polys>\n    </Piece>\n  </PolyData>\n");

    let mut blocks: Vec<Block> = mesh.arrays.iter().map(|a| Block::Float(a.data)).collect();
    blocks.push(Block::Float(ArrayData::F64(&coords)));
    blocks.push(Block::Int(&conn));
    blocks.push(Block::Int(&offsets));
    write_blocks(path, &xml, &blocks)
}

/// A `.pvd` collection: a time series of `.vti` or `.vtp` files ParaView opens as one.
#[derive(Debug, Default, Clone)]
pub struct PvdCollection {
    entries: Vec<(f64, usize, String)>,
}

impl PvdCollection {
    /// An empty collection.
    pub fn new() -> Self {
        Self::default()
    }

    /// Adds `file` (relative to the `.pvd`'s folder) at simulation time `time`, as part
    /// `part` (e.g. 0 for the coarse level, 1 for the fine level).
    pub fn push(&mut self, time: f64, part: usize, file: impl Into<String>) {
        self.entries.push((time, part, file.into()));
    }

    /// Number of entries.
    pub fn len(&self) -> usize {
        self.entries.len()
    }

    /// Whether the collection has no entries.
    pub fn is_empty(&self) -> bool {
        self.entries.is_empty()
    }

    /// Writes the collection to `path`, replacing any earlier version atomically.
    pub fn write(&self, path: &Path) -> Result<(), VtkWriteError> {
        let mut xml = String::from(
            "<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"1.0\">\n  <Collection>\n",
        );
        for (time, part, file) in &self.entries {
            xml.push_str(&format!(
                "    <DataSet timestep=\"{time}\" part=\"{part}\" file=\"{}\"/>\n",
                escape_attr(file)
            ));
        }
        xml.push_str("  </Collection>\n</VTKFile>\n");
        atomic_write(path, |out| out.write_all(xml.as_bytes()))
    }
}

fn check_arrays(path: &Path, arrays: &[DataArray], points: usize) -> Result<(), VtkWriteError> {
    for a in arrays {
        let expected = points * a.components;
        if a.data.len() != expected || !(a.components == 1 || a.components == 3) {
            return Err(VtkWriteError::BadArray {
                path: path.to_path_buf(),
                name: a.name.to_string(),
                len: a.data.len(),
                expected,
            });
        }
    }
    Ok(())
}

/// Tracks offsets into the appended-data section while arrays are declared.
#[derive(Default)]
struct AppendedBlock {
    offset: usize,
}

impl AppendedBlock {
    fn declare(&mut self, a: &DataArray) -> String {
        self.declare_raw(a.name, a.data.vtk_type(), a.components, a.data.byte_len())
    }

    fn declare_raw(&mut self, name: &str, ty: &str, components: usize, bytes: usize) -> String {
        let line = format!(
            "        <DataArray type=\"{ty}\" Name=\"{}\" NumberOfComponents=\"{components}\" \
             format=\"appended\" offset=\"{}\"/>\n",
            escape_attr(name),
            self.offset
        );
        // Each block is an 8-byte length header followed by the data.
        self.offset += 8 + bytes;
        line
    }
}

enum Block<'a> {
    Float(ArrayData<'a>),
    Int(&'a [i64]),
}

fn write_file(path: &Path, xml: &str, arrays: &[ArrayData]) -> Result<(), VtkWriteError> {
    let blocks: Vec<Block> = arrays.iter().map(|&a| Block::Float(a)).collect();
    write_blocks(path, xml, &blocks)
}

fn write_blocks(path: &Path, xml: &str, blocks: &[Block]) -> Result<(), VtkWriteError> {
    atomic_write(path, |out| {
        out.write_all(xml.as_bytes())?;
        out.write_all(b"  <AppendedData encoding=\"raw\">\n   _")?;
        for b in blocks {
            match b {
                Block::Float(a) => {
                    out.write_all(&(a.byte_len() as u64).to_le_bytes())?;
                    a.write_le(out)?;
                }
                Block::Int(d) => {
                    out.write_all(&(8 * d.len() as u64).to_le_bytes())?;
                    d.iter().try_for_each(|v| out.write_all(&v.to_le_bytes()))?;
                }
            }
        }
        out.write_all(b"\n  </AppendedData>\n</VTKFile>\n")
    })
}

/// Writes through `fill` by the workspace's atomic-file policy
/// ([`shared::files::write_atomic_with`]: `path.tmp`, fsync, rename).
fn atomic_write(
    path: &Path,
    fill: impl FnOnce(&mut BufWriter<File>) -> io::Result<()>,
) -> Result<(), VtkWriteError> {
    shared::files::write_atomic_with(path, fill).map_err(|source| VtkWriteError::Io {
        path: path.to_path_buf(),
        source,
    })
}

fn escape_attr(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('"', "&quot;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Reads appended block `k` (0-based) of a file written by this module.
    fn appended_block(bytes: &[u8], k: usize) -> Vec<u8> {
        let marker = b"<AppendedData encoding=\"raw\">\n   _";
        let start = bytes
            .windows(marker.len())
            .position(|w| w == marker)
            .expect("appended data present")
            + marker.len();
        let mut at = start;
        for i in 0..=k {
            let len = u64::from_le_bytes(bytes[at..at + 8].try_into().unwrap()) as usize;
            if i == k {
                return bytes[at + 8..at + 8 + len].to_vec();
            }
            at += 8 + len;
        }
        unreachable!()
    }

    fn offsets(xml: &str) -> Vec<usize> {
        xml.match_indices("offset=\"")
            .map(|(i, m)| {
                let rest = &xml[i + m.len()..];
                rest[..rest.find('"').unwrap()].parse().unwrap()
            })
            .collect()
    }

    #[test]
    fn vti_round_trips_arrays_and_offsets() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("f.vti");
        let rho: Vec<f32> = (0..24).map(|i| 1.0 + i as f32 * 0.01).collect();
        let u: Vec<f64> = (0..72).map(|i| i as f64 * -0.5).collect();
        let image = ImageData {
            dims: [2, 3, 4],
            origin: [1.0, 2.0, 3.0],
            spacing: 2.0,
            arrays: vec![
                DataArray {
                    name: "density",
                    components: 1,
                    data: ArrayData::F32(&rho),
                },
                DataArray {
                    name: "velocity",
                    components: 3,
                    data: ArrayData::F64(&u),
                },
            ],
        };
        write_vti(&path, &image).unwrap();
        let bytes = std::fs::read(&path).unwrap();
        let xml = String::from_utf8_lossy(&bytes);
        assert!(xml.contains("WholeExtent=\"0 1 0 2 0 3\""));
        assert!(xml.contains("Spacing=\"2 2 2\""));
        assert_eq!(offsets(&xml), vec![0, 8 + 4 * 24]);
        let b0 = appended_block(&bytes, 0);
        let back: Vec<f32> = b0
            .chunks(4)
            .map(|c| f32::from_le_bytes(c.try_into().unwrap()))
            .collect();
        assert_eq!(back, rho);
        let b1 = appended_block(&bytes, 1);
        let back: Vec<f64> = b1
            .chunks(8)
            .map(|c| f64::from_le_bytes(c.try_into().unwrap()))
            .collect();
        assert_eq!(back, u);
        assert!(!dir.path().join("f.vti.tmp").exists());
    }

    #[test]
    fn vtp_writes_mesh_and_refuses_bad_indices() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("plate.vtp");
        let pts = [
            [0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [0.0, 1.0, 0.0],
            [1.0, 1.0, 0.5],
        ];
        let tris = [[0, 1, 2], [1, 3, 2]];
        let force: Vec<f64> = (0..12).map(f64::from).collect();
        let mesh = PolyData {
            points: &pts,
            triangles: &tris,
            arrays: vec![DataArray {
                name: "force",
                components: 3,
                data: ArrayData::F64(&force),
            }],
        };
        write_vtp(&path, &mesh).unwrap();
        let bytes = std::fs::read(&path).unwrap();
        let conn = appended_block(&bytes, 2);
        let conn: Vec<i64> = conn
            .chunks(8)
            .map(|c| i64::from_le_bytes(c.try_into().unwrap()))
            .collect();
        assert_eq!(conn, vec![0, 1, 2, 1, 3, 2]);
        let offs = appended_block(&bytes, 3);
        let offs: Vec<i64> = offs
            .chunks(8)
            .map(|c| i64::from_le_bytes(c.try_into().unwrap()))
            .collect();
        assert_eq!(offs, vec![3, 6]);

        let bad = [[0, 1, 7]];
        let err = write_vtp(
            &dir.path().join("bad.vtp"),
            &PolyData {
                triangles: &bad,
                ..mesh
            },
        )
        .unwrap_err()
        .to_string();
        assert!(err.contains("bad.vtp") && err.contains("point 7"), "{err}");
        assert!(!dir.path().join("bad.vtp").exists());
    }

    #[test]
    fn wrong_array_length_names_the_array() {
        let dir = tempfile::tempdir().unwrap();
        let rho = vec![1.0f32; 5];
        let image = ImageData {
            dims: [2, 2, 2],
            origin: [0.0; 3],
            spacing: 1.0,
            arrays: vec![DataArray {
                name: "density",
                components: 1,
                data: ArrayData::F32(&rho),
            }],
        };
        let err = write_vti(&dir.path().join("x.vti"), &image)
            .unwrap_err()
            .to_string();
        assert!(err.contains("`density` has 5 values, expected 8"), "{err}");
    }

    #[test]
    fn pvd_lists_entries() {
        let dir = tempfile::tempdir().unwrap();
        let mut pvd = PvdCollection::new();
        pvd.push(0.0, 0, "coarse_000000.vti");
        pvd.push(0.0, 1, "fine_000000.vti");
        let path = dir.path().join("fields.pvd");
        pvd.write(&path).unwrap();
        let text = std::fs::read_to_string(&path).unwrap();
        assert_eq!(text.matches("<DataSet").count(), 2);
        assert!(text.contains("part=\"1\" file=\"fine_000000.vti\""));
    }
}
