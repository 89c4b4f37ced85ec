//! Procedurally varied training shapes (beyond the paper's two training objects).
//!
//! An object spec `gen:<kind>` in the data-generation object list means "a new
//! random shape of this kind for every sample", drawn from the sample's seed. The
//! size ranges are broad, fixed in advance, and not fitted to the test objects.

use nalgebra::{Isometry3, Point3, Vector3};
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use vantage_sim::Mesh;

/// Segments around the axis of generated solids of revolution.
const SEGMENTS: u32 = 32;

/// The kinds of generated shapes.
pub const SHAPE_KINDS: [&str; 4] = ["prism", "cylinder", "bowl", "compound"];

/// The prefix of a generated-shape object spec.
pub const GENERATED_PREFIX: &str = "gen:";

/// A random shape of `kind` (one of [`SHAPE_KINDS`]) and a name that records its
/// dimensions (millimetres); `None` for an unknown kind.
///
/// - `prism`: box, sides 35-85 mm, height 80-200 mm.
/// - `cylinder`: radius 20-45 mm, height 60-200 mm; half of them open-topped
///   (3-5 mm wall), like a glass or a can.
/// - `bowl`: rim radius 50-90 mm, height 35-70 mm, 4 mm wall.
/// - `compound`: a box with a second, narrower box standing off-centre on it.
///
/// ```
/// use rand::SeedableRng;
/// let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
/// let (name, mesh) = vantage_episode::generated_shape("bowl", &mut rng).unwrap();
/// assert!(name.starts_with("gen:bowl"));
/// assert!(mesh.signed_volume() > 0.0);
/// ```
pub fn generated_shape(kind: &str, rng: &mut ChaCha8Rng) -> Option<(String, Mesh)> {
    let mm = |v: f32| (v * 1000.0).round() as i32;
    match kind {
        "prism" => {
            let (w, d, h) = (
                rng.random_range(0.035..0.085f32),
                rng.random_range(0.035..0.085f32),
                rng.random_range(0.08..0.2f32),
            );
            let mesh = Mesh::cuboid(Vector3::new(w, d, h), Point3::new(0.0, 0.0, h / 2.0));
            Some((format!("gen:prism{}x{}x{}", mm(w), mm(d), mm(h)), mesh))
        }
        "cylinder" => {
            let (r, h) = (
                rng.random_range(0.02..0.045f32),
                rng.random_range(0.06..0.2f32),
            );
            if rng.random_bool(0.5) {
                let wall = rng.random_range(0.003..0.005f32);
                let inner = r - wall;
                let profile = [
                    (0.0, 0.0),
                    (r, 0.0),
                    (r, h),
                    (inner, h),
                    (inner, wall),
                    (0.0, wall),
                ];
                Some((
                    format!("gen:cup{}x{}", mm(r), mm(h)),
                    Mesh::revolve(&profile, SEGMENTS),
                ))
            } else {
                Some((
                    format!("gen:cylinder{}x{}", mm(r), mm(h)),
                    Mesh::cylinder(r, h, SEGMENTS),
                ))
            }
        }
        "bowl" => {
            let (r, h) = (
                rng.random_range(0.05..0.09f32),
                rng.random_range(0.035..0.07f32),
            );
            let foot = r * rng.random_range(0.4..0.6f32);
            Some((
                format!("gen:bowl{}x{}", mm(r), mm(h)),
                bowl(r, foot, h, 0.004, 0.005),
            ))
        }
        "compound" => {
            let (w, d, h) = (
                rng.random_range(0.05..0.1f32),
                rng.random_range(0.04..0.07f32),
                rng.random_range(0.03..0.08f32),
            );
            let mut mesh = Mesh::cuboid(Vector3::new(w, d, h), Point3::new(0.0, 0.0, h / 2.0));
            let (w2, d2, h2) = (
                w * rng.random_range(0.3..0.6f32),
                d * rng.random_range(0.5..0.9f32),
                rng.random_range(0.04..0.12f32),
            );
            let x = (w - w2) / 2.0 * rng.random_range(-1.0..1.0f32);
            let top = Mesh::cuboid(Vector3::new(w2, d2, h2), Point3::new(0.0, 0.0, h2 / 2.0));
            mesh.append(&top.transformed(&Isometry3::translation(f64::from(x), 0.0, f64::from(h))));
            Some((
                format!("gen:compound{}x{}x{}+{}", mm(w), mm(d), mm(h), mm(h2)),
                mesh,
            ))
        }
        _ => None,
    }
}

/// A bowl: flat foot, walls curving up (elliptic quarter) to the rim.
fn bowl(radius: f32, foot: f32, height: f32, wall: f32, bottom: f32) -> Mesh {
    const STEPS: usize = 10;
    let quarter = |t: f32| {
        let a = t * std::f32::consts::FRAC_PI_2;
        (a.sin(), 1.0 - a.cos())
    };
    let mut profile = vec![(0.0, 0.0)];
    for k in 0..=STEPS {
        let (s, c) = quarter(k as f32 / STEPS as f32);
        profile.push((foot + (radius - foot) * s, height * c));
    }
    let (ri, fi) = (radius - wall, foot - wall);
    for k in (0..=STEPS).rev() {
        let (s, c) = quarter(k as f32 / STEPS as f32);
        profile.push((fi + (ri - fi) * s, bottom + (height - bottom) * c));
    }
    profile.push((0.0, bottom));
    Mesh::revolve(&profile, SEGMENTS)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn every_kind_gives_a_closed_outward_solid_on_the_table() {
        for kind in SHAPE_KINDS {
            for seed in 0..10u64 {
                let mut rng = ChaCha8Rng::seed_from_u64(seed);
                let (name, mesh) = generated_shape(kind, &mut rng).unwrap();
                let (lo, hi) = mesh.bounds().unwrap();
                assert!(
                    lo.z.abs() < 1e-6 && hi.z > 0.03 && hi.z < 0.21,
                    "{kind} seed {seed} {name}: z {lo} {hi}"
                );
                assert!(mesh.signed_volume() > 0.0, "{kind} seed {seed} {name}");
            }
        }
        assert!(generated_shape("teapot", &mut ChaCha8Rng::seed_from_u64(0)).is_none());
    }
}
