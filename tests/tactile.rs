//! The tactile skin: tests that state the physics they check.

use grasplab::model::builtin::{builtin_hand, resolve_object};
use grasplab::model::scene::{ExplicitGrasp, Scene};
use grasplab::sim::trial::{Phase, TrialSetup};
use grasplab::sim::{run_trial, trial_seed};
use grasplab::tactile::layout::PadLayout;
use grasplab::tactile::pressure::{Scratch, pad_pressures};
use grasplab::tactile::raycast::FastPart;
use grasplab::tactile::sensor::moments;
use grasplab::tactile::{SkinLayout, TactileSensor};
use parry3d::shape::SharedShape;
use rapier3d::math::{Pose, Rotation, Vector};

const THICKNESS: f32 = 0.004;
const STIFFNESS: f32 = 2.5e7;

/// The Barrett palm pad (rows of 5/7/7/5 cells, 10 mm on an 11 mm pitch) with its frame at the origin.
fn palm_pad() -> PadLayout {
    SkinLayout::new(&builtin_hand("barrett").unwrap()).pads[0].clone()
}

fn press(pad: &PadLayout, x_w_pad: Pose, parts: &[(Pose, SharedShape)], force: f32, kernel: bool) -> Vec<f32> {
    let prepared: Vec<FastPart> = parts.iter().map(|(_, s)| FastPart::new(s)).collect();
    let parts: Vec<(Pose, &FastPart)> = parts.iter().map(|(p, _)| *p).zip(prepared.iter()).collect();
    let mut out = vec![0.0; pad.size()];
    pad_pressures(
        pad,
        &x_w_pad,
        &parts,
        force,
        THICKNESS,
        STIFFNESS,
        kernel,
        &mut Scratch::default(),
        &mut out,
    );
    out
}

fn total_force(pad: &PadLayout, kpa: &[f32]) -> f32 {
    pad.taxels.iter().zip(kpa).map(|(t, p)| p * 1000.0 * t.area).sum()
}

fn image(pad: &PadLayout, kpa: &[f32]) -> Vec<f32> {
    let mut img = vec![0.0; pad.rows * pad.cols];
    for (t, v) in pad.taxels.iter().zip(kpa) {
        img[t.row * pad.cols + t.col] = *v;
    }
    img
}

/// A 10 x 10 x 4 cm box whose bottom face has sunk `depth` below the pad surface, tilted by `tilt` about the pad's y axis.
fn flat_box(depth: f32, tilt: f32) -> Vec<(Pose, SharedShape)> {
    let rot = Rotation::from_rotation_y(tilt);
    let center = Vector::new(0.0, 0.0, 0.02 - depth);
    vec![(Pose::from_parts(center, rot), SharedShape::cuboid(0.05, 0.05, 0.02))]
}

#[test]
fn a_flat_box_pressed_squarely_gives_a_uniform_patch_carrying_the_force() {
    let pad = palm_pad();
    for kernel in [false, true] {
        let p = press(&pad, Pose::IDENTITY, &flat_box(0.0005, 0.0), 12.0, kernel);
        let first = p[0];
        assert!(first > 0.0);
        for v in &p {
            assert!((v - first).abs() < 1e-3 * first, "not uniform: {v} vs {first}");
        }
        // 12 N over 24 cells of 1 cm^2: 5 kPa each.
        assert!((first - 5.0).abs() < 1e-3, "{first}");
        assert!((total_force(&pad, &p) - 12.0).abs() < 1e-3);
    }
}

#[test]
fn a_tilted_box_moves_the_centroid_toward_the_pressed_edge() {
    let pad = palm_pad();
    let flat = moments(
        &image(&pad, &press(&pad, Pose::IDENTITY, &flat_box(0.0005, 0.0), 12.0, true)),
        pad.rows,
        pad.cols,
    );
    // Tilting about y lowers the box's +x side: rows (pad x) of higher index press harder.
    let tilted = moments(
        &image(&pad, &press(&pad, Pose::IDENTITY, &flat_box(0.0005, 0.02), 12.0, true)),
        pad.rows,
        pad.cols,
    );
    let (row_flat, row_tilted) = (flat[2] / flat[0], tilted[2] / tilted[0]);
    let (col_flat, col_tilted) = (flat[1] / flat[0], tilted[1] / tilted[0]);
    assert!(
        (row_flat - 1.5).abs() < 1e-3,
        "the flat patch is centred: row {row_flat}"
    );
    assert!(
        row_tilted > row_flat + 0.1,
        "centroid row {row_tilted} did not move toward the pressed edge"
    );
    assert!(
        (col_tilted - col_flat).abs() < 1e-3,
        "a tilt about y leaves the column centroid"
    );
    assert!((total_force(&pad, &press(&pad, Pose::IDENTITY, &flat_box(0.0005, 0.02), 12.0, true)) - 12.0).abs() < 1e-3);
}

#[test]
fn a_sphere_makes_a_round_blob_peaking_under_its_centre() {
    let pad = palm_pad();
    // Centre the sphere over the taxel at row 1, column 3.
    let under = pad.taxels.iter().position(|t| t.row == 1 && t.col == 3).unwrap();
    let c = pad.taxels[under].center;
    let ball = vec![(
        Pose::from_translation(Vector::new(c.x, c.y, 0.035 - 0.001)),
        SharedShape::ball(0.035),
    )];
    let p = press(&pad, Pose::IDENTITY, &ball, 8.0, false);
    let peak = p.iter().copied().fold(0.0f32, f32::max);
    assert_eq!(p[under], peak, "the peak is under the centre");
    // Symmetric left and right of the centre column.
    let at = |r: usize, col: usize| pad.taxels.iter().position(|t| t.row == r && t.col == col).map(|i| p[i]);
    assert!((at(1, 2).unwrap() - at(1, 4).unwrap()).abs() < 1e-3 * peak);
    // Falls off with distance, and far taxels stay at zero.
    assert!(at(1, 2).unwrap() < peak && at(1, 1).unwrap() < at(1, 2).unwrap());
    assert_eq!(at(1, 6).unwrap(), 0.0);
    assert!((total_force(&pad, &p) - 8.0).abs() < 1e-3);
}

#[test]
fn no_force_or_a_near_miss_reads_zero() {
    let pad = palm_pad();
    // Touching geometrically but no solver force: nothing.
    assert!(
        press(&pad, Pose::IDENTITY, &flat_box(0.0005, 0.0), 0.0, true)
            .iter()
            .all(|v| *v == 0.0)
    );
    // 1 mm above the pad (inside a speculative contact margin): the solver applies no force.
    assert!(
        press(&pad, Pose::IDENTITY, &flat_box(-0.001, 0.0), 0.0, true)
            .iter()
            .all(|v| *v == 0.0)
    );
    // Farther than the foam's thickness, even a force finds no taxel to press.
    assert!(
        press(&pad, Pose::IDENTITY, &flat_box(-0.01, 0.0), 5.0, true)
            .iter()
            .all(|v| *v == 0.0)
    );
}

#[test]
fn rotating_the_whole_scene_leaves_the_readings_unchanged() {
    let pad = palm_pad();
    let under = pad.taxels[9].center;
    let parts = vec![
        (
            Pose::from_translation(Vector::new(under.x, under.y, 0.03 - 0.0012)),
            SharedShape::ball(0.03),
        ),
        (
            Pose::from_parts(Vector::new(0.02, -0.01, 0.02 - 0.0002), Rotation::from_rotation_x(0.05)),
            SharedShape::cuboid(0.01, 0.02, 0.02),
        ),
    ];
    let reference = press(&pad, Pose::IDENTITY, &parts, 9.0, true);
    for (axis, angle, shift) in [
        (Vector::X, 1.0, Vector::new(0.3, -0.2, 0.5)),
        (Vector::new(1.0, 2.0, 3.0), 2.5, Vector::new(-1.0, 0.0, 2.0)),
    ] {
        let x = Pose::from_parts(shift, Rotation::from_axis_angle(axis.normalize(), angle));
        let moved: Vec<(Pose, SharedShape)> = parts.iter().map(|(p, s)| (x * *p, s.clone())).collect();
        let p = press(&pad, x, &moved, 9.0, true);
        for (a, b) in reference.iter().zip(&p) {
            assert!(
                (a - b).abs() <= 1e-3 * reference.iter().copied().fold(0.0, f32::max),
                "{a} vs {b}"
            );
        }
    }
}

/// The reference grasp: the Barrett hand closing from above on the 0.3 kg cylinder, spread
/// aiming all three fingers at it, read by the skin every step.
fn reference_grasp() -> (
    grasplab::model::HandModel,
    Vec<grasplab::tactile::TactileFrame>,
    SkinLayout,
) {
    let mut scene = Scene::default();
    scene.grasp.explicit = Some(ExplicitGrasp {
        depth: -0.01,
        preshape: [("spread".to_string(), 0.62)].into_iter().collect(),
        ..Default::default()
    });
    let hand = builtin_hand("barrett").unwrap();
    let objects = vec![resolve_object(&scene.objects[0]).unwrap()];
    let layout = SkinLayout::new(&hand);
    let setup = TrialSetup {
        scene: &scene,
        hand: &hand,
        objects: &objects,
        record: false,
    };
    let frames = {
        let mut sensor = TactileSensor::new(&hand, &layout, 0, trial_seed(1, 0), true);
        let r = run_trial(&setup, 0, &mut sensor);
        assert_eq!(r.outcome, grasplab::sim::Outcome::Held, "{}", r.reason);
        sensor.frames
    };
    (hand, frames, layout)
}

/// Connected (4-neighbour) groups of active cells in an image.
fn patches(img: &[f32], rows: usize, cols: usize) -> Vec<usize> {
    let mut seen = vec![false; img.len()];
    let mut sizes = Vec::new();
    for start in 0..img.len() {
        if img[start] <= 0.0 || seen[start] {
            continue;
        }
        let (mut stack, mut n) = (vec![start], 0);
        seen[start] = true;
        while let Some(i) = stack.pop() {
            n += 1;
            let (r, c) = (i / cols, i % cols);
            let mut near = Vec::new();
            if r > 0 {
                near.push(i - cols)
            }
            if r + 1 < rows {
                near.push(i + cols)
            }
            if c > 0 {
                near.push(i - 1)
            }
            if c + 1 < cols {
                near.push(i + 1)
            }
            for j in near {
                if img[j] > 0.0 && !seen[j] {
                    seen[j] = true;
                    stack.push(j);
                }
            }
        }
        sizes.push(n);
    }
    sizes
}

#[test]
fn each_touching_fingertip_shows_one_contiguous_patch_of_at_least_three_taxels() {
    let (hand, frames, layout) = reference_grasp();
    let hold: Vec<_> = frames.iter().filter(|f| f.phase == Some(Phase::Hold)).collect();
    assert!(!hold.is_empty());
    let last = hold.last().unwrap();
    let mut touching = 0;
    for pad in layout.pads.iter().filter(|p| p.name.ends_with("_tip")) {
        let link_force: f32 = last.links.iter().filter(|l| l.body == pad.body).map(|l| l.force).sum();
        if link_force <= 0.0 {
            continue;
        }
        touching += 1;
        let img = image(pad, &last.values[pad.address..pad.address + pad.size()]);
        let sizes = patches(&img, pad.rows, pad.cols);
        assert_eq!(sizes.len(), 1, "{}: {} patches", pad.name, sizes.len());
        assert!(
            sizes[0] >= 3,
            "{}: patch of {} taxels ({})",
            pad.name,
            sizes[0],
            hand.bodies[pad.body].name
        );
    }
    assert_eq!(touching, 3, "all three fingertips touch the cylinder");
}

#[test]
fn taxel_forces_add_up_to_the_solvers_contact_force_in_steady_contact() {
    let (_, frames, layout) = reference_grasp();
    let mut worst: f32 = 0.0;
    for f in frames.iter().filter(|f| f.phase == Some(Phase::Hold)) {
        for (pi, pad) in layout.pads.iter().enumerate().filter(|(_, p)| p.name.ends_with("_tip")) {
            let link: f32 = f.links.iter().filter(|l| l.body == pad.body).map(|l| l.force).sum();
            if link > 0.5 {
                worst = worst.max((f.taxel_force[pi] - link).abs() / link);
            }
        }
    }
    // The skin's total is the pad's share of the solver's normal force between that link and
    // the object: equal unless part of the contact falls off the pad or a taxel saturates.
    println!("worst relative difference between skin and solver force: {worst:.2e}");
    assert!(worst < 0.02, "worst relative difference {worst}");
}
