//! The OBJ loader: tobj, fed through a guard that counts lines and checks
//! face indices first, its errors named in the project's own terms.

use super::{check_triangle, ObjLocation, ObjProblem, SceneError};
use srdh_core::Triangle;
use std::io::{self, BufRead, BufReader, Read};
use std::path::Path;

impl ObjProblem {
    /// The project's name for one of the parser's errors, and whether the
    /// parser reports it only when the face's group ends.
    fn of(error: &tobj::LoadError) -> (ObjProblem, bool) {
        use tobj::LoadError as E;
        match error {
            E::UnrecognizedCharacter => (ObjProblem::UnrecognizedCharacter, false),
            E::PositionParseError => (ObjProblem::Position, false),
            E::ScalingByZeroError => (ObjProblem::ScalingByZero, false),
            E::ColorParseError => (ObjProblem::Color, false),
            E::NormalParseError => (ObjProblem::Normal, false),
            E::TexcoordParseError => (ObjProblem::TexCoord, false),
            E::FaceParseError => (ObjProblem::Face, false),
            E::MaterialParseError => (ObjProblem::Material, false),
            E::InvalidObjectName => (ObjProblem::ObjectName, false),
            E::InvalidPolygon => (ObjProblem::Polygon, true),
            E::FaceVertexOutOfBounds => (ObjProblem::FaceVertexOutOfBounds, true),
            E::FaceTexCoordOutOfBounds => (ObjProblem::FaceTexCoordOutOfBounds, true),
            E::FaceNormalOutOfBounds => (ObjProblem::FaceNormalOutOfBounds, true),
            E::FaceColorOutOfBounds => (ObjProblem::FaceColorOutOfBounds, true),
            _ => (ObjProblem::Read, false),
        }
    }
}

/// Hands an OBJ file to tobj one line at a time, counting lines (tobj's
/// errors carry no position) and checking each face's indices first: tobj
/// computes `index·3 + 2` for normals and texture coordinates without a
/// checked multiply, so a face index near `usize::MAX` (a relative index
/// reaching before the first element wraps there) would overflow inside it.
/// On a bad index the guard ends the input, so tobj sees nothing after it.
struct ObjLines<R> {
    inner: R,
    line: Vec<u8>,
    /// How much of `line` tobj has consumed.
    consumed: usize,
    /// Lines handed out so far.
    lines: usize,
    /// Positions, texture coordinates and normals defined so far.
    defined: [usize; 3],
    bad_index: Option<BadIndex>,
    /// The first line that is not UTF-8.
    not_utf8: Option<usize>,
}

/// A face index [`ObjLines`] refused.
struct BadIndex {
    line: usize,
    index: i64,
    kind: usize,
    defined: usize,
}

/// The OBJ element kinds a face vertex `v/vt/vn` refers to, in that order.
const OBJ_INDEX_KINDS: [&str; 3] = ["position", "texture coordinate", "normal"];

impl<R: BufRead> ObjLines<R> {
    fn new(inner: R) -> Self {
        ObjLines {
            inner,
            line: Vec::new(),
            consumed: 0,
            lines: 0,
            defined: [0; 3],
            bad_index: None,
            not_utf8: None,
        }
    }

    /// The line tobj last read (it reads a line, then parses it).
    fn current_line(&self) -> usize {
        self.lines.max(1)
    }

    /// Tally element definitions and check face indices on one line, split
    /// into words as tobj splits it.
    fn check(&mut self) {
        let Ok(text) = std::str::from_utf8(&self.line) else {
            self.not_utf8 = Some(self.lines);
            return;
        };
        let mut words = text.split_whitespace();
        match words.next() {
            Some("v") => self.defined[0] += 1,
            Some("vt") => self.defined[1] += 1,
            Some("vn") => self.defined[2] += 1,
            Some("f" | "l") => {
                for vertex in words {
                    for (kind, part) in vertex.split('/').enumerate().take(3) {
                        // What does not parse, tobj rejects itself.
                        let Ok(index) = part.parse::<i64>() else { continue };
                        let defined = self.defined[kind];
                        let fits = match index {
                            0 => false,
                            i if i < 0 => i.unsigned_abs() <= defined as u64,
                            i => i <= i64::from(u32::MAX),
                        };
                        if !fits {
                            self.bad_index = Some(BadIndex {
                                line: self.lines,
                                index,
                                kind,
                                defined,
                            });
                            return;
                        }
                    }
                }
            }
            _ => {}
        }
    }
}

impl<R: BufRead> Read for ObjLines<R> {
    fn read(&mut self, buf: &mut [u8]) -> io::Result<usize> {
        let available = self.fill_buf()?;
        let n = available.len().min(buf.len());
        buf[..n].copy_from_slice(&available[..n]);
        self.consume(n);
        Ok(n)
    }
}

impl<R: BufRead> BufRead for ObjLines<R> {
    fn fill_buf(&mut self) -> io::Result<&[u8]> {
        if self.consumed == self.line.len() && self.bad_index.is_none() {
            self.line.clear();
            self.consumed = 0;
            if self.inner.read_until(b'\n', &mut self.line)? > 0 {
                self.lines += 1;
                // A UTF-8 byte-order mark, as some editors write, is not part
                // of the first line's text.
                if self.lines == 1 && self.line.starts_with(b"\xEF\xBB\xBF") {
                    self.line.drain(..3);
                }
                self.check();
                if self.bad_index.is_some() {
                    self.line.clear();
                }
            }
        }
        Ok(&self.line[self.consumed..])
    }

    fn consume(&mut self, amount: usize) {
        self.consumed = (self.consumed + amount).min(self.line.len());
    }
}

/// Parse an OBJ mesh into triangles, in file order.
///
/// Polygons are fan-triangulated `(v0, vk, vk+1)` (tobj's `triangulate`), the
/// groups and objects tobj splits the file into are concatenated in file
/// order, and materials are ignored (a missing `.mtl` is fine). Points and
/// lines, and faces of fewer than three vertices, are not surfaces and are
/// dropped. `path` names the file in errors.
///
/// # Errors
/// [`SceneError::Obj`] with the line tobj stopped at,
/// [`SceneError::ObjIndex`] for a face index no file can satisfy,
/// [`SceneError::EmptyMesh`], and the vertex checks of [`check_triangle`].
pub fn parse_obj(reader: impl BufRead, path: impl AsRef<Path>) -> Result<Vec<Triangle>, SceneError> {
    let path = path.as_ref();
    let mut reader = ObjLines::new(reader);
    let options = tobj::LoadOptions {
        triangulate: true,
        ignore_points: true,
        ignore_lines: true,
        ..Default::default()
    };
    // Materials play no part in shadow rays; never open the `.mtl`.
    let loaded = tobj::load_obj_buf(&mut reader, &options, |_| Ok(Default::default()));
    if let Some(line) = reader.not_utf8 {
        return Err(SceneError::ObjNotUtf8 {
            path: path.to_owned(),
            line,
        });
    }
    if let Some(bad) = reader.bad_index {
        return Err(SceneError::ObjIndex {
            path: path.to_owned(),
            line: bad.line,
            index: bad.index,
            kind: OBJ_INDEX_KINDS[bad.kind],
            defined: bad.defined,
        });
    }
    let models = match loaded {
        Ok((models, _materials)) => models,
        Err(error) => {
            let line = reader.current_line();
            let (problem, at_group_end) = ObjProblem::of(&error);
            let location = if at_group_end {
                ObjLocation::GroupEndingAt(line)
            } else {
                ObjLocation::Line(line)
            };
            return Err(SceneError::Obj {
                path: path.to_owned(),
                location,
                problem,
            });
        }
    };
    let mut triangles = Vec::with_capacity(models.iter().map(|m| m.mesh.indices.len() / 3).sum());
    for model in &models {
        let mesh = &model.mesh;
        // tobj has already checked every index against the positions.
        let vertex = |i: u32| {
            let i = i as usize * 3;
            [mesh.positions[i], mesh.positions[i + 1], mesh.positions[i + 2]]
        };
        for face in mesh.indices.chunks_exact(3) {
            let triangle = Triangle::new(vertex(face[0]), vertex(face[1]), vertex(face[2]));
            check_triangle(path, triangles.len(), &triangle)?;
            triangles.push(triangle);
        }
    }
    if triangles.is_empty() {
        return Err(SceneError::EmptyMesh {
            path: path.to_owned(),
        });
    }
    Ok(triangles)
}

/// Load an OBJ file (see [`parse_obj`]).
///
/// # Errors
/// [`SceneError::MeshRead`] when the file cannot be opened, and everything
/// [`parse_obj`] reports.
pub fn load_obj(path: impl AsRef<Path>) -> Result<Vec<Triangle>, SceneError> {
    let path = path.as_ref();
    let read_err = |source| SceneError::MeshRead {
        path: path.to_owned(),
        source,
    };
    crate::input::check_regular_file(path).map_err(read_err)?;
    let file = std::fs::File::open(path).map_err(read_err)?;
    parse_obj(BufReader::with_capacity(1 << 20, file), path)
}
