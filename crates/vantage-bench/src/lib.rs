//! Peer benchmarks of Vantage against Open3D and NumPy (see `benches/peers/`).
//!
//! The `vantage-bench` binary builds the shared scene ([`BenchScene`]), exports it
//! (one OBJ mesh, the camera, the input clouds as `.npy`) for the Python peer, and
//! times Vantage's side of each operation on the same inputs ([`timing::time`]).
//! The crate's Criterion benches time the same operations on the same scene.

pub mod npy;
pub mod scene;
pub mod timing;

pub use scene::BenchScene;
