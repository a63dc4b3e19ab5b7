//! Mesh files into one [`Mesh`]: OBJ (+MTL), PLY, glTF 2.0 and STL, chosen by extension.
//!
//! Every loader reads the whole file into memory first, so a truncated file is an error at a
//! known place rather than a short read, and declared counts are checked against the bytes that
//! are really there before anything is allocated for them. A texture that cannot be read is a
//! warning, not an error: the material keeps its diffuse color.

mod builder;
mod gltf;
mod obj;
mod ply;
mod stl;
mod texture;

use std::path::Path;

use crate::error::{IoError, Location, Result};
use crate::mesh::Mesh;

/// A loaded mesh and what went wrong without stopping the load (missing textures, skipped
/// primitives), one human-readable line each.
#[derive(Debug, Clone)]
pub struct Loaded {
    pub mesh: Mesh,
    pub warnings: Vec<String>,
}

/// The mesh file formats persp reads.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MeshFormat {
    Obj,
    Ply,
    /// `.gltf` (JSON, with `.bin` files or data URIs) and `.glb` (binary container).
    Gltf,
    Stl,
}

impl MeshFormat {
    /// The format named by a path's extension (case-insensitive).
    ///
    /// ```
    /// use persp_io::MeshFormat;
    /// assert_eq!(MeshFormat::from_path("a/b.GLB".as_ref()).unwrap(), MeshFormat::Gltf);
    /// assert!(MeshFormat::from_path("mesh.fbx".as_ref()).unwrap_err().to_string().contains("unsupported"));
    /// ```
    pub fn from_path(path: &Path) -> Result<Self> {
        let ext = path.extension().and_then(|e| e.to_str()).unwrap_or("").to_ascii_lowercase();
        match ext.as_str() {
            "obj" => Ok(MeshFormat::Obj),
            "ply" => Ok(MeshFormat::Ply),
            "gltf" | "glb" => Ok(MeshFormat::Gltf),
            "stl" => Ok(MeshFormat::Stl),
            _ => Err(IoError::unsupported(path, format!("mesh format {ext:?} (expected .obj, .ply, .gltf, .glb or .stl)"))),
        }
    }
}

/// Loads a mesh file, choosing the format by extension.
///
/// ```no_run
/// let loaded = persp_io::load_mesh("bunny.ply").unwrap();
/// for w in &loaded.warnings { eprintln!("warning: {w}"); }
/// println!("{} triangles", loaded.mesh.triangles().len());
/// ```
pub fn load_mesh(path: impl AsRef<Path>) -> Result<Loaded> {
    let path = path.as_ref();
    let format = MeshFormat::from_path(path)?;
    let bytes = std::fs::read(path).map_err(|e| IoError::io(path, e))?;
    let mut warnings = Vec::new();
    let mesh = match format {
        MeshFormat::Obj => obj::load(path, &bytes, &mut warnings),
        MeshFormat::Ply => ply::load(path, &bytes, &mut warnings),
        MeshFormat::Gltf => gltf::load(path, &bytes, &mut warnings),
        MeshFormat::Stl => stl::load(path, &bytes, &mut warnings),
    }?;
    Ok(Loaded { mesh, warnings })
}

/// A core check failing on loaded data is the file's fault: say which file.
fn in_file(path: &Path) -> impl Fn(IoError) -> IoError + '_ {
    move |e| match e {
        IoError::Core(core) => IoError::parse(path, Location::File, core.to_string()),
        other => other,
    }
}
