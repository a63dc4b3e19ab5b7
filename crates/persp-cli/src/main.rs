//! The `persp` binary: a thin shell over [`persp_cli::run`], which the Python package's console
//! script calls too.

fn main() {
    std::process::exit(persp_cli::run(std::env::args_os()));
}
