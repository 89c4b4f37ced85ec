//! End-to-end grasp synthesis on sampled boxes and tables.

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use vantage_core::{Cloud, Point};
use vantage_grasp::{FailReason, Grasp, GraspError, GraspParams, Gripper, ParamsError, synthesize};

/// Points on all six faces of a box of `size` standing on `z = 0`, centred on the z
/// axis in its own frame, spacing about `s`, mapped through `world_from_box`.
fn box_surface(size: Vector3<f32>, s: f32, world_from_box: &Isometry3<f32>) -> Vec<Point> {
    let n = size.map(|e| (e / s).round().max(1.0) as usize);
    let mut out = Vec::new();
    for i in 0..=n.x {
        for j in 0..=n.y {
            for k in 0..=n.z {
                if i == 0 || i == n.x || j == 0 || j == n.y || k == 0 || k == n.z {
                    let f = Vector3::new(
                        i as f32 / n.x as f32,
                        j as f32 / n.y as f32,
                        k as f32 / n.z as f32,
                    );
                    let p = Point::new(-0.5 * size.x, -0.5 * size.y, 0.0) + size.component_mul(&f);
                    out.push(world_from_box * p);
                }
            }
        }
    }
    out
}

/// A 40 x 40 cm table top at `z = 0`, 3 mm spacing.
fn table() -> Cloud {
    let n = 134;
    Cloud {
        points: (0..n)
            .flat_map(|i| {
                (0..n).map(move |j| Point::new(i as f32 * 0.003 - 0.2, j as f32 * 0.003 - 0.2, 0.0))
            })
            .collect(),
    }
}

/// A 1 cm lattice of points in `[lo, hi]` for which `keep` holds.
fn lattice(lo: Vector3<f32>, hi: Vector3<f32>, keep: impl Fn(&Point) -> bool) -> Cloud {
    let n = (hi - lo).map(|e| (e / 0.01).floor() as usize);
    let mut points = Vec::new();
    for i in 0..=n.x {
        for j in 0..=n.y {
            for k in 0..=n.z {
                let p = Point::from(lo + Vector3::new(i as f32, j as f32, k as f32) * 0.01);
                if keep(&p) {
                    points.push(p);
                }
            }
        }
    }
    Cloud { points }
}

/// Whether `p` (box frame) is inside the box of `size` grown by `margin`.
fn in_box(p: &Point, size: Vector3<f32>, margin: f32) -> bool {
    p.x.abs() <= 0.5 * size.x + margin
        && p.y.abs() <= 0.5 * size.y + margin
        && p.z <= size.z + margin
}

/// The axis of the box faces the contacts lie on, when they lie on opposite faces.
fn opposite_faces(
    grasp: &Grasp,
    size: Vector3<f32>,
    box_from_world: &Isometry3<f32>,
    tol: f32,
) -> Option<usize> {
    let [a, b] = grasp.contacts.map(|c| box_from_world * c);
    let centre = Vector3::new(0.0, 0.0, 0.5 * size.z);
    let (a, b) = (a - centre, b - centre);
    (0..3).find(|&k| {
        let h = 0.5 * size[k];
        (a[k].abs() - h).abs() < tol && (b[k].abs() - h).abs() < tol && a[k] * b[k] < 0.0
    })
}

fn gripper_of(grasp: &Grasp, params: &GraspParams) -> Gripper {
    Gripper::new(&params.gripper, grasp.width + 2.0 * params.finger_clearance)
}

#[test]
fn box_on_table_is_grasped_across_opposite_faces() {
    let size = Vector3::new(0.05, 0.04, 0.08);
    let object = Cloud {
        points: box_surface(size, 0.002, &Isometry3::identity()),
    };
    let (table, params) = (table(), GraspParams::default());
    let out = synthesize(&object, &table, &Cloud::new(), &params).unwrap();
    assert!(out.success && out.reason.is_none(), "{out:?}");
    assert!(
        out.pairs_scored > 0 && out.candidates_checked >= 1,
        "{out:?}"
    );
    let g = out.grasp.as_ref().unwrap();
    let axis =
        opposite_faces(g, size, &Isometry3::identity(), 0.004).unwrap_or_else(|| panic!("{g:?}"));
    assert!(
        axis < 2,
        "a top/bottom pair cannot be grasped on the table: {g:?}"
    );
    assert!((g.width - size[axis]).abs() < 0.004, "{g:?}");
    assert!(
        g.width <= params.max_width() && g.quality >= params.quality_threshold,
        "{g:?}"
    );
    // Normals point out of the box at each contact: along the face normal, away
    // from the other contact, so nearly opposite each other.
    let ab = g.contacts[1] - g.contacts[0];
    assert!(
        g.normals[0].dot(&ab) < 0.0 && g.normals[1].dot(&ab) > 0.0,
        "{g:?}"
    );
    assert!(g.normals[0].dot(&g.normals[1]) < -0.95, "{g:?}");
    // The reported pose is consistent and collision-free.
    let tcp = g.pose.translation.vector.cast::<f32>();
    assert!(
        (tcp - nalgebra::center(&g.contacts[0], &g.contacts[1]).coords).norm() < 1e-5,
        "{g:?}"
    );
    let z = g.pose.rotation * Vector3::z();
    assert!((z.cast::<f32>() - g.approach).norm() < 1e-5, "{g:?}");
    let pose = g.pose;
    assert!(
        !gripper_of(g, &params).collides(&pose, &table.points),
        "{g:?}"
    );
    assert!(
        !gripper_of(g, &params).collides(&pose, &object.points),
        "{g:?}"
    );
}

#[test]
fn randomized_boxes_are_grasped_on_opposite_faces() {
    let seed = 0x5eed_0003;
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let (table, params) = (table(), GraspParams::default());
    for case in 0..12 {
        let narrow = rng.random_range(0.02..0.06);
        let long = rng.random_range(0.03..0.14);
        let height = rng.random_range(0.04..0.12);
        let size = if rng.random_bool(0.5) {
            Vector3::new(narrow, long, height)
        } else {
            Vector3::new(long, narrow, height)
        };
        let yaw = rng.random_range(0.0..std::f32::consts::TAU);
        let shift = Vector3::new(
            rng.random_range(-0.05..0.05),
            rng.random_range(-0.05..0.05),
            0.0,
        );
        let world_from_box = Isometry3::from_parts(
            Translation3::from(shift),
            UnitQuaternion::from_euler_angles(0.0, 0.0, yaw),
        );
        let ctx = format!("seed {seed} case {case}: size {size:?} yaw {yaw} shift {shift:?}");
        let object = Cloud {
            points: box_surface(size, 0.002, &world_from_box),
        };
        let out = synthesize(&object, &table, &Cloud::new(), &params).unwrap();
        assert!(out.success, "{ctx}: {out:?}");
        let g = out.grasp.as_ref().unwrap();
        let axis = opposite_faces(g, size, &world_from_box.inverse(), 0.004)
            .unwrap_or_else(|| panic!("{ctx}: {g:?}"));
        assert!(size[axis] <= params.max_width() + 0.004, "{ctx}: {g:?}");
        assert!((g.width - size[axis]).abs() < 0.004, "{ctx}: {g:?}");
        assert!(
            !gripper_of(g, &params).collides(&g.pose, &table.points),
            "{ctx}: {g:?}"
        );
        assert!(
            !gripper_of(g, &params).collides(&g.pose, &object.points),
            "{ctx}: {g:?}"
        );
        let lowest = gripper_of(g, &params)
            .local_corners()
            .map(|c| (g.pose.cast::<f32>() * c).z)
            .fold(f32::MAX, f32::min);
        assert!(lowest >= 0.0, "{ctx}: gripper dips to z = {lowest}: {g:?}");
    }
}

#[test]
fn approach_is_perpendicular_to_the_major_axis() {
    // A bar lying along x: approaching along the bar is possible but not preferred.
    let size = Vector3::new(0.2, 0.04, 0.04);
    let object = Cloud {
        points: box_surface(size, 0.002, &Isometry3::identity()),
    };
    let out = synthesize(&object, &table(), &Cloud::new(), &GraspParams::default()).unwrap();
    let g = out.grasp.unwrap_or_else(|| panic!("{:?}", out.reason));
    assert!(g.approach.x.abs() < 0.2, "{g:?}");
}

#[test]
fn box_wider_than_the_opening_has_no_good_pair() {
    let size = Vector3::repeat(0.1);
    let object = Cloud {
        points: box_surface(size, 0.002, &Isometry3::identity()),
    };
    let params = GraspParams::default();
    let out = synthesize(&object, &table(), &Cloud::new(), &params).unwrap();
    assert!(!out.success, "{out:?}");
    match out.reason {
        Some(FailReason::NoPairAboveThreshold {
            best_quality,
            threshold,
        }) => {
            assert!(best_quality < threshold, "{out:?}");
            // The best pair is still reported, so its quality can be shown.
            let g = out.grasp.as_ref().unwrap();
            assert_eq!(g.quality, best_quality);
            assert!(g.width <= params.max_width());
        }
        Some(FailReason::NoPairInWidthRange { .. }) => assert!(out.grasp.is_none()),
        ref other => panic!("unexpected {other:?}"),
    }
}

#[test]
fn empty_or_tiny_clouds_have_too_few_points() {
    let params = GraspParams::default();
    let out = synthesize(&Cloud::new(), &table(), &Cloud::new(), &params).unwrap();
    assert_eq!(
        out.reason,
        Some(FailReason::TooFewPoints {
            points: 0,
            needed: 2
        })
    );
    assert!(!out.success && out.grasp.is_none());
    let two = Cloud {
        points: vec![Point::new(0.0, 0.0, 0.05), Point::new(0.04, 0.0, 0.05)],
    };
    let out = synthesize(&two, &Cloud::new(), &Cloud::new(), &params).unwrap();
    assert!(
        matches!(out.reason, Some(FailReason::TooFewPoints { points: 0, .. })),
        "{out:?}"
    );
}

#[test]
fn invalid_params_are_an_error() {
    let params = GraspParams {
        opening: 0.0,
        ..Default::default()
    };
    let err = synthesize(&Cloud::new(), &Cloud::new(), &Cloud::new(), &params).unwrap_err();
    assert!(matches!(
        err,
        GraspError::InvalidParams(ParamsError::NotPositive {
            name: "opening",
            ..
        })
    ));
}

#[test]
fn unexplored_space_blocks_grasps_through_it() {
    // The box was seen from above along +-y: its +-y faces and top are known, the
    // space around it was never observed. Its points are those seen.
    let size = Vector3::new(0.1, 0.04, 0.05);
    let seen: Vec<Point> = box_surface(size, 0.002, &Isometry3::identity())
        .into_iter()
        .filter(|p| p.y.abs() > 0.5 * size.y - 1e-4 || p.z > size.z - 1e-4)
        .collect();
    let object = Cloud { points: seen };
    let (table, params) = (table(), GraspParams::default());
    let (lo, hi) = (Vector3::new(-0.2, -0.2, 0.005), Vector3::new(0.2, 0.2, 0.3));

    // With nothing unexplored, the known faces are grasped.
    let out = synthesize(&object, &table, &Cloud::new(), &params).unwrap();
    assert!(out.success, "{out:?}");

    // Unseen space all around: every grasp would pass through it.
    let around = lattice(lo, hi, |p| !in_box(p, size, 0.003));
    let out = synthesize(&object, &table, &around, &params).unwrap();
    assert!(!out.success && out.grasp.is_none(), "{out:?}");
    assert!(
        matches!(out.reason, Some(FailReason::AllCandidatesCollide { checked }) if checked > 0),
        "{out:?}"
    );

    // Unseen space on the -x side only: the grasp keeps the whole gripper out of it.
    let behind = lattice(lo, hi, |p| p.x < 0.0 && !in_box(p, size, 0.003));
    let out = synthesize(&object, &table, &behind, &params).unwrap();
    let g = out.grasp.as_ref().unwrap_or_else(|| panic!("{out:?}"));
    assert!(out.success, "{out:?}");
    assert!(
        !gripper_of(g, &params).collides(&g.pose, &behind.points),
        "{g:?}"
    );
    assert!(g.contacts.iter().all(|c| c.x > 0.0), "{g:?}");
}

#[test]
fn contact_refinement_grasps_a_thin_wall_whose_face_points_are_offset() {
    // A 6 mm plate standing in the air, one point per 4 mm voxel on each face, the
    // points of the near face 1.9 mm off those of the far face sideways: the raw pairs
    // score 180 - 2 atan(1.9 / 6) = 144.9 degrees, below the threshold, while each
    // point stands for a patch that holds an exactly antipodal contact.
    let (v, gap, off) = (0.004f32, 0.006f32, 0.0019f32);
    let mut points = Vec::new();
    for j in 0..10 {
        for k in 0..10 {
            let (y, z) = (j as f32 * v, 0.10 + k as f32 * v);
            points.push(Point::new(gap, y, z));
            points.push(Point::new(0.0, y + off, z));
        }
    }
    let object = Cloud { points };
    let params = GraspParams {
        voxel: v,
        normal_k: 5,
        normal_radius: 0.0045,
        min_patch_neighbours: 2,
        refine_offset: 0.5 * v,
        ..Default::default()
    };
    let refined = synthesize(&object, &Cloud::new(), &Cloud::new(), &params).unwrap();
    assert!(refined.success, "{:?}", refined.reason);
    let grasp = refined.grasp.unwrap();
    assert!(grasp.quality > 179.0, "{grasp:?}");
    assert!((grasp.width - gap).abs() < 1e-4, "{grasp:?}");
    // The slid contact stays on its face, within the offset of a face point.
    for c in grasp.contacts {
        assert!(c.x.abs() < 1e-5 || (c.x - gap).abs() < 1e-5, "{c:?}");
        let nearest = object
            .points
            .iter()
            .map(|p| (p - c).norm())
            .fold(f32::INFINITY, f32::min);
        assert!(nearest <= 0.5 * v + 1e-5, "{c:?}: {nearest}");
    }

    let raw = GraspParams {
        refine_offset: 0.0,
        ..params
    };
    let outcome = synthesize(&object, &Cloud::new(), &Cloud::new(), &raw).unwrap();
    match outcome.reason {
        Some(FailReason::NoPairAboveThreshold { best_quality, .. }) => {
            assert!((best_quality - 144.9).abs() < 0.5, "{best_quality}")
        }
        other => panic!("expected no pair above the threshold, got {other:?}"),
    }
}
