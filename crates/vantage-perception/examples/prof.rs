use std::time::Instant;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use vantage_core::{Intrinsics, Point};
fn main() {
    let k = Intrinsics::default();
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let mut pts = Vec::new();
    for v in 0..k.height { for u in 0..k.width {
        let ray = k.unproject(u as f64, v as f64, 1.0);
        let on_box = (ray.x * 0.35).abs() < 0.1 && (ray.y * 0.35).abs() < 0.1;
        let depth = if on_box { 0.35 } else { 0.5 } + rng.random_range(-0.001..0.001);
        let p = ray * depth;
        pts.push(Point::new(p.x as f32, p.y as f32, 0.5 - p.z as f32));
    }}
    let mut best = f64::MAX;
    for _ in 0..30 {
        let t = Instant::now();
        let n = vantage_perception::voxel_downsample(&pts, 0.0075).unwrap().len();
        best = best.min(t.elapsed().as_secs_f64());
        std::hint::black_box(n);
    }
    println!("voxel min {:.2} ms", best * 1e3);
    let mut sorted: Vec<u64> = pts.iter().enumerate().map(|(i,p)| ((((p.x*133.0).floor() as i64 + 1000) as u64) << 40) | i as u64).collect();
    let mut best = f64::MAX;
    for _ in 0..30 { let mut s = sorted.clone(); let t = Instant::now(); s.sort_unstable(); best = best.min(t.elapsed().as_secs_f64()); }
    sorted.sort_unstable();
    println!("sort_unstable min {:.2} ms", best * 1e3);
}
