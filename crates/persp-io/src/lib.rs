//! # persp-io: meshes in, images and G-buffers out
//!
//! - [`load_mesh`]: OBJ (+MTL), PLY, glTF 2.0 and STL into one [`Mesh`] ([`load`](mod@load)
//!   says what each format supports).
//!
//! Errors ([`IoError`]) name the file and the line or byte offset at fault.

pub mod error;
pub mod load;
pub mod mesh;

pub use error::{IoError, Location, Result};
pub use load::{Loaded, MeshFormat, load_mesh};
pub use mesh::{Material, Mesh, MeshData, Texture};
