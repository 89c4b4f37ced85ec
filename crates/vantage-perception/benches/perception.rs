//! Criterion benches of the perception hot paths (filled in below).
fn main() {}
