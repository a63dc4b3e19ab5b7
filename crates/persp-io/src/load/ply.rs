//! PLY, ASCII and binary (both byte orders), parsed element by element with `ply-rs-bw`.
//!
//! Driving the parser one element at a time (rather than `read_ply`) is what lets every error
//! name its line (ASCII) or byte offset (binary), and lets the declared element counts be checked
//! against the bytes left after the header before anything is allocated for them.
//!
//! Read: `vertex` with `x y z` (required), `nx ny nz`, colors `red green blue [alpha]` (integer
//! types scaled by their maximum, floats as they are), texture coordinates `u v`, `s t`,
//! `texture_u texture_v` or `texture_s texture_t` (v flipped to persp's top-left origin); `face` with a `vertex_indices` (or
//! `vertex_index`) list, polygons fan-triangulated. Other elements and properties are skipped.

use std::io::BufRead;
use std::path::Path;

use ply_rs_bw::parser::{Parser, Reader};
use ply_rs_bw::ply::{ElementDef, Encoding, Header, Property, PropertyAccess, PropertyType, ScalarType};

use persp_core::texture::flip_v;

use super::builder::fan;
use crate::error::{IoError, Location, Result};
use crate::mesh::{Mesh, MeshData};

/// Vertex property slots: position, normal, color, uv.
const SLOTS: [&[&str]; 12] = [
    &["x"],
    &["y"],
    &["z"],
    &["nx"],
    &["ny"],
    &["nz"],
    &["red", "r", "diffuse_red"],
    &["green", "g", "diffuse_green"],
    &["blue", "b", "diffuse_blue"],
    &["alpha", "a", "diffuse_alpha"],
    &["u", "s", "texture_u", "texture_s"],
    &["v", "t", "texture_v", "texture_t"],
];
const COLOR: usize = 6;

fn slot(name: &str) -> Option<usize> {
    SLOTS.iter().position(|names| names.contains(&name))
}

/// One element of any kind: the vertex slots it fills and the face's index list.
struct Row {
    values: [f64; 12],
    indices: Vec<i64>,
}

impl PropertyAccess for Row {
    fn new() -> Self {
        Row { values: [0.0; 12], indices: Vec::new() }
    }

    fn set_property(&mut self, name: &str, property: Property) -> ply_rs_bw::ply::PropertyAccessResult {
        use Property::*;
        let list: Option<Vec<i64>> = match &property {
            ListChar(v) => Some(v.iter().map(|&i| i as i64).collect()),
            ListUChar(v) => Some(v.iter().map(|&i| i as i64).collect()),
            ListShort(v) => Some(v.iter().map(|&i| i as i64).collect()),
            ListUShort(v) => Some(v.iter().map(|&i| i as i64).collect()),
            ListInt(v) => Some(v.iter().map(|&i| i as i64).collect()),
            ListUInt(v) => Some(v.iter().map(|&i| i as i64).collect()),
            _ => None,
        };
        if let Some(list) = list {
            if name == "vertex_indices" || name == "vertex_index" {
                self.indices = list;
            }
        } else if let Some(k) = slot(name) {
            let (value, max) = match property {
                Char(v) => (v as f64, i8::MAX as f64),
                UChar(v) => (v as f64, u8::MAX as f64),
                Short(v) => (v as f64, i16::MAX as f64),
                UShort(v) => (v as f64, u16::MAX as f64),
                Int(v) => (v as f64, i32::MAX as f64),
                UInt(v) => (v as f64, u32::MAX as f64),
                Float(v) => (v as f64, 1.0),
                Double(v) => (v, 1.0),
                _ => return ply_rs_bw::ply::PropertyAccessResult::Ignored,
            };
            self.values[k] = if (COLOR..COLOR + 4).contains(&k) { value / max } else { value };
        }
        ply_rs_bw::ply::PropertyAccessResult::Set
    }
}

/// Where the payload reader is, to name it in errors.
struct Cursor<'a> {
    rest: &'a [u8],
    total: usize,
    /// The 1-based line of the next ASCII line.
    line: usize,
}

impl Cursor<'_> {
    fn offset(&self) -> u64 {
        (self.total - self.rest.len()) as u64
    }
}

pub(crate) fn load(path: &Path, bytes: &[u8], _warnings: &mut Vec<String>) -> Result<Mesh> {
    let parser = Parser::<Row>::new();
    let mut reader = Reader::new(bytes);
    let header = parser
        .read_header(&mut reader)
        .map_err(|e| IoError::parse(path, e.line().map_or(Location::File, Location::Line), first_line(&e.to_string())))?;
    let mut cur = Cursor { line: reader.line(), rest: reader.into_inner(), total: bytes.len() };
    check_counts(path, &header, cur.rest.len())?;
    let find = |name: &str| header.elements.get(name);
    let vertex = find("vertex").ok_or_else(|| IoError::parse(path, Location::File, "no `vertex` element"))?;
    for axis in ["x", "y", "z"] {
        if !vertex.properties.contains_key(axis) {
            return Err(IoError::parse(path, Location::File, format!("the vertex element has no `{axis}` property")));
        }
    }
    let has = |k: usize| SLOTS[k].iter().any(|n| vertex.properties.contains_key(*n));
    let mut vertices = Vec::new();
    let mut triangles = Vec::new();
    for (name, def) in &header.elements {
        let face = name == "face";
        for i in 0..def.count {
            let at = location(&header, &cur);
            let row = read_row(&parser, &header, def, &mut cur)
                .map_err(|msg| IoError::parse(path, at, format!("element {name} {i} of {}: {msg}", def.count)))?;
            if name == "vertex" {
                vertices.push(row.values);
            } else if face {
                let count = vertex.count;
                if let Some(&bad) = row.indices.iter().find(|&&v| v < 0 || v as u64 >= count as u64) {
                    return Err(IoError::parse(path, at, format!("face {i} refers to vertex {bad}, but there are {count} vertices")));
                }
                let polygon: Vec<u32> = row.indices.iter().map(|&v| v as u32).collect();
                fan(&polygon, &mut triangles);
            }
        }
    }
    let column =
        |ks: std::ops::Range<usize>| -> Vec<Vec<f32>> { vertices.iter().map(|v| ks.clone().map(|k| v[k] as f32).collect()).collect() };
    let rows3 = |k: usize| column(k..k + 3).into_iter().map(|v| [v[0], v[1], v[2]]).collect::<Vec<_>>();
    let data = MeshData {
        positions: rows3(0),
        normals: (has(3) && has(4) && has(5)).then(|| rows3(3)),
        colors: (has(COLOR) && has(COLOR + 1) && has(COLOR + 2)).then(|| {
            let alpha = has(COLOR + 3);
            vertices.iter().map(|v| [v[6] as f32, v[7] as f32, v[8] as f32, if alpha { v[9] as f32 } else { 1.0 }]).collect()
        }),
        // PLY's uv origin is the bottom-left (OpenGL's, as in OBJ); persp's is the top-left.
        uvs: (has(10) && has(11)).then(|| {
            let mut uv: Vec<[f32; 2]> = vertices.iter().map(|v| [v[10] as f32, v[11] as f32]).collect();
            flip_v(&mut uv);
            uv
        }),
        triangles,
        ..Default::default()
    };
    Mesh::new(data).map_err(super::in_file(path))
}

fn location(header: &Header, cur: &Cursor) -> Location {
    match header.encoding {
        Encoding::Ascii => Location::Line(cur.line),
        _ => Location::Byte(cur.offset()),
    }
}

/// Reads one element at the cursor; errors are plain messages (the caller adds the place).
fn read_row(parser: &Parser<Row>, header: &Header, def: &ElementDef, cur: &mut Cursor) -> Result<Row, String> {
    let result = match header.encoding {
        Encoding::Ascii => {
            let mut line = String::new();
            match (&mut cur.rest).read_line(&mut line) {
                Ok(0) => return Err("the file ends before this element".into()),
                Ok(_) => {}
                Err(e) => return Err(e.to_string()),
            }
            cur.line += 1;
            parser.read_ascii_element(line.trim_end_matches(['\r', '\n']), def)
        }
        Encoding::BinaryBigEndian => parser.read_big_endian_element(&mut cur.rest, def),
        Encoding::BinaryLittleEndian => parser.read_little_endian_element(&mut cur.rest, def),
    };
    result.map_err(|e| match e.kind() {
        std::io::ErrorKind::UnexpectedEof => "the file ends inside this element".to_string(),
        _ => first_line(&e.to_string()),
    })
}

/// ply-rs messages carry the offending text on later lines; one line is enough for persp's.
fn first_line(msg: &str) -> String {
    msg.lines().next().unwrap_or("").trim_start_matches(|c: char| c.is_ascii_digit() || c == ':' || c == ' ').to_string()
}

/// The fewest bytes an element can take: binary sums its scalar sizes (a list at least its
/// count); ASCII needs a digit and a separator per property.
fn min_bytes(encoding: Encoding, def: &ElementDef) -> u64 {
    def.properties
        .values()
        .map(|p| match (encoding, &p.data_type) {
            (Encoding::Ascii, _) => 2,
            (_, PropertyType::Scalar(s)) | (_, PropertyType::List(s, _)) => scalar_size(s),
        })
        .sum()
}

fn scalar_size(s: &ScalarType) -> u64 {
    match s {
        ScalarType::Char | ScalarType::UChar => 1,
        ScalarType::Short | ScalarType::UShort => 2,
        ScalarType::Int | ScalarType::UInt | ScalarType::Float => 4,
        ScalarType::Double => 8,
    }
}

/// Refuses headers that declare more elements than the payload can hold.
fn check_counts(path: &Path, header: &Header, payload: usize) -> Result<()> {
    let mut need = 0u64;
    for (name, def) in &header.elements {
        need = need.saturating_add((def.count as u64).saturating_mul(min_bytes(header.encoding, def).max(1)));
        if need > payload as u64 + 1 {
            return Err(IoError::limit(
                path,
                format!("the header declares {} `{name}` elements, more than the {payload} bytes after it can hold", def.count),
            ));
        }
    }
    Ok(())
}
