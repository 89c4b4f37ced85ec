//! The mesh loaders: arbitrary bytes as an OBJ and as an STL (binary or ASCII) file
//! must load or give an error, never panic.
#![no_main]

use std::path::PathBuf;
use std::sync::OnceLock;

use libfuzzer_sys::fuzz_target;

fn files() -> &'static [PathBuf; 2] {
    static FILES: OnceLock<[PathBuf; 2]> = OnceLock::new();
    FILES.get_or_init(|| {
        let dir = std::env::temp_dir();
        let id = std::process::id();
        [
            dir.join(format!("vantage-fuzz-{id}.obj")),
            dir.join(format!("vantage-fuzz-{id}.stl")),
        ]
    })
}

fuzz_target!(|bytes: &[u8]| {
    for path in files() {
        if std::fs::write(path, bytes).is_ok()
            && let Ok(mesh) = vantage_sim::load_mesh(path, 0.001)
        {
            assert!(!mesh.is_empty());
        }
    }
});
