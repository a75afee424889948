//! Golden-image tests of the renderer (feature `render`): reference scenes of the default
//! Barrett-on-cylinder trial (and of a mug, drawn from its surface) at 320x240, compared with
//! the PNGs in `tests/golden/`.
//! The tolerance passes rasteriser noise (another Mesa build, GL instead of Vulkan) and must
//! fail a 1-degree change of a finger joint or of the camera: both are tested here.
//!
//! Regenerate the references after an intended change:
//! `GRASPLAB_BLESS=1 cargo test --features render --test render`.
//! Without any graphics adapter the tests fail when `CI` is set and otherwise skip, saying
//! which packages to install.
#![cfg(feature = "render")]

use std::path::PathBuf;
use std::sync::{Mutex, OnceLock};

use grasplab::model::builtin;
use grasplab::model::hand::ActuatorRole;
use grasplab::model::scene::Scene;
use grasplab::model::{HandModel, ObjectModel};
use grasplab::render::golden::{self, Verdict};
use grasplab::render::{
    Camera, CameraPreset, Captured, Contacts, Layers, Moment, ObjectLooks, Pads, RenderError, Renderer, RgbaImage,
    colormap, legend, scene,
};
use grasplab::sim::world::{Snapshot, hand_body_poses};
use grasplab::tactile::SkinLayout;

/// Pictures of the reference scenes: small, to keep the repository lean.
const SIZE: [u32; 2] = [320, 240];

/// The lowest score (image-compare's RGB root-mean-square similarity, 1.0 identical) a picture
/// may have against its reference. Measured here: identical renders 1.0; one level of noise on
/// every 97th pixel 0.9996, 16 levels on 10 pixels 0.9993 (both must pass); a finger joint
/// turned by 1 degree 0.9964, the camera turned by 1 degree 0.9885 or less (both must fail).
const MIN_SCORE: f64 = 0.998;

struct Fixture {
    scene: Scene,
    hand: HandModel,
    objects: Vec<ObjectModel>,
    layout: SkinLayout,
}

impl Fixture {
    fn of(scene: Scene) -> Fixture {
        let hand = builtin::resolve_hand(&scene.hand).expect("built-in hand");
        let objects = scene
            .objects
            .iter()
            .map(|o| builtin::resolve_object(o).expect("built-in object"))
            .collect();
        let layout = SkinLayout::new(&hand);
        Fixture {
            scene,
            hand,
            objects,
            layout,
        }
    }

    /// The friction the solver used between the hand and each object.
    fn friction(&self) -> Vec<f32> {
        self.objects
            .iter()
            .map(|o| grasplab::assess::solver_friction(self.scene.physics.hand_friction, o))
            .collect()
    }
}

fn fixture() -> &'static Fixture {
    static F: OnceLock<Fixture> = OnceLock::new();
    F.get_or_init(|| Fixture::of(Scene::default()))
}

/// A generated mug (an object with a surface of its own) grasped from the side.
fn mug_fixture() -> &'static Fixture {
    static F: OnceLock<Fixture> = OnceLock::new();
    F.get_or_init(|| {
        let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("assets/scenes/mug-side.toml");
        Fixture::of(Scene::load(&path).expect("the mug scene"))
    })
}

fn mug_shot() -> &'static Captured {
    static S: OnceLock<Captured> = OnceLock::new();
    S.get_or_init(|| {
        let f = mug_fixture();
        grasplab::render::capture(&f.scene, &f.hand, &f.objects, &f.layout, 0, Moment::Closed)
            .expect("the mug trial closes")
    })
}

fn shot(moment: Moment) -> &'static Captured {
    static APPROACH: OnceLock<Captured> = OnceLock::new();
    static CLOSED: OnceLock<Captured> = OnceLock::new();
    let cell = match moment {
        Moment::Approach => &APPROACH,
        Moment::Closed => &CLOSED,
        other => panic!("no cached shot for {other:?}"),
    };
    cell.get_or_init(|| {
        let f = fixture();
        grasplab::render::capture(&f.scene, &f.hand, &f.objects, &f.layout, 0, moment).expect("the default trial")
    })
}

/// The shared renderer, or `None` (after saying why) where no adapter exists and `CI` is unset.
fn renderer() -> Option<&'static Mutex<Renderer>> {
    static R: OnceLock<Option<Mutex<Renderer>>> = OnceLock::new();
    R.get_or_init(|| match Renderer::new() {
        Ok(r) => Some(Mutex::new(r)),
        Err(e @ RenderError::NoAdapter(_)) if std::env::var_os("CI").is_none() => {
            // Straight to stderr: the test harness would swallow an eprintln of a passing test.
            use std::io::Write as _;
            let _ = writeln!(std::io::stderr(), "SKIPPED render tests (CI is not set): {e}");
            None
        }
        Err(e) => panic!("render tests need an adapter (CI is set): {e}"),
    })
    .as_ref()
}

fn golden_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests").join("golden")
}

/// How a picture draws what it shows beyond the hand and the pads.
#[derive(Clone, Copy)]
enum Draw {
    /// As `grasplab render` does by default: objects from their surfaces where they have one.
    Plain,
    /// The same with the contacts (`--contacts`) of `Captured::contacts`.
    Contacts(&'static [grasplab::sim::world::HandContact]),
    /// Objects by their convex pieces.
    Pieces,
}

/// A picture of a snapshot of the default scene with the pads coloured and the legend drawn.
fn picture(r: &Mutex<Renderer>, snapshot: &Snapshot, taxels: &[f32], camera: &Camera) -> RgbaImage {
    picture_of(r, fixture(), snapshot, taxels, camera, Draw::Plain)
}

/// A picture of a snapshot of `f`'s scene with the pads coloured and the legend drawn.
fn picture_of(
    r: &Mutex<Renderer>,
    f: &Fixture,
    snapshot: &Snapshot,
    taxels: &[f32],
    camera: &Camera,
    draw: Draw,
) -> RgbaImage {
    let max_kpa = colormap::pressure_scale(
        taxels.iter().copied().fold(0.0, f32::max),
        f.hand.skin.saturation_kpa as f32,
    );
    let pads = Pads {
        hand: &f.hand,
        layout: &f.layout,
        values: taxels,
        max_kpa,
    };
    let look = scene::HandLook::visual(&f.hand).expect("the built-in hand's visuals");
    let objects = match draw {
        Draw::Pieces => ObjectLooks::default(),
        _ => ObjectLooks::of(&f.objects),
    };
    let friction = f.friction();
    let contacts = match draw {
        Draw::Contacts(c) => Some(Contacts {
            contacts: c,
            friction: &friction,
        }),
        _ => None,
    };
    let layers = Layers {
        hand: Some(&look),
        objects: Some(&objects),
        pads: Some(&pads),
        contacts: contacts.as_ref(),
    };
    let list = scene::build(snapshot, f.scene.target, &layers, &Default::default());
    let mut p = r.lock().unwrap().render(&list, camera, SIZE).expect("render");
    legend::draw(&mut p, max_kpa);
    p
}

fn preset(s: &Captured, p: CameraPreset) -> Camera {
    preset_of(fixture(), s, p)
}

fn preset_of(f: &Fixture, s: &Captured, p: CameraPreset) -> Camera {
    let pads = Pads {
        hand: &f.hand,
        layout: &f.layout,
        values: &s.taxels,
        max_kpa: 1.0,
    };
    p.camera(&scene::focus(&s.snapshot, f.scene.target, Some(&pads)))
}

fn check(name: &str, p: &RgbaImage) {
    match golden::check(name, p, &golden_dir(), MIN_SCORE) {
        Ok(Verdict::Blessed(path)) => eprintln!("blessed {}", path.display()),
        Ok(Verdict::Matched(s)) => eprintln!("{name}: score {s:.6}"),
        Err(e) => panic!("{e}"),
    }
}

/// While blessing, the references are being rewritten: tests that read them wait for the next run.
fn blessing() -> bool {
    std::env::var(golden::BLESS_VAR).is_ok_and(|v| v == "1")
}

fn reference(name: &str) -> RgbaImage {
    let path = golden_dir().join(format!("{name}.png"));
    image::open(&path)
        .unwrap_or_else(|e| panic!("cannot read {} ({e}); bless first", path.display()))
        .into_rgba8()
}

#[test]
fn golden_open_hand_beside_the_object() {
    let Some(r) = renderer() else { return };
    let s = shot(Moment::Approach);
    // The approach leaves the fingers open: nothing presses the pads yet.
    assert!(s.taxels.iter().all(|&v| v == 0.0));
    check(
        "open_hand",
        &picture(r, &s.snapshot, &s.taxels, &preset(s, CameraPreset::Side)),
    );
}

#[test]
fn golden_closed_grasp_with_lit_pads() {
    let Some(r) = renderer() else { return };
    let s = shot(Moment::Closed);
    assert!(
        s.taxels.iter().any(|&v| v > 0.0),
        "the closed grasp presses some taxels"
    );
    check(
        "closed_grasp",
        &picture(r, &s.snapshot, &s.taxels, &preset(s, CameraPreset::Front)),
    );
}

#[test]
fn golden_pad_close_up() {
    let Some(r) = renderer() else { return };
    let s = shot(Moment::Closed);
    check(
        "pad_close_up",
        &picture(r, &s.snapshot, &s.taxels, &preset(s, CameraPreset::Pads)),
    );
}

#[test]
fn the_same_scene_and_camera_give_the_same_bytes() {
    let Some(r) = renderer() else { return };
    let s = shot(Moment::Closed);
    let camera = preset(s, CameraPreset::Front);
    let a = picture(r, &s.snapshot, &s.taxels, &camera);
    let b = picture(r, &s.snapshot, &s.taxels, &camera);
    assert!(a.as_raw() == b.as_raw(), "two renders of one scene differ");
    let (score, _) = golden::score(&a, &b).unwrap();
    eprintln!("identical: score {score:.6}");
    assert_eq!(score, 1.0);
}

/// The snapshot with joint `joint` turned by `delta` rad: every body below it moves as forward
/// kinematics says, the rest stays.
fn turn_joint(snapshot: &Snapshot, hand: &HandModel, q: &[f32], joint: usize, delta: f32) -> Snapshot {
    let x_w_palm = snapshot.hand[0].pose * hand.x_b_palm;
    let (mut before, mut after) = (Vec::new(), Vec::new());
    hand_body_poses(hand, x_w_palm, q, &mut before);
    let mut q2 = q.to_vec();
    q2[joint] += delta;
    hand_body_poses(hand, x_w_palm, &q2, &mut after);
    let mut out = snapshot.clone();
    for (b, body) in out.hand.iter_mut().enumerate() {
        let moved = after[b] * before[b].inverse();
        body.pose = moved * body.pose;
        for part in &mut body.parts {
            part.pose = moved * part.pose;
        }
    }
    out
}

#[test]
fn a_one_degree_joint_change_fails_the_golden_check() {
    let Some(r) = renderer() else { return };
    if blessing() {
        return;
    }
    let f = fixture();
    let s = shot(Moment::Closed);
    // The first closing joint: a finger's proximal joint, which carries the distal link with it.
    let joint = f
        .hand
        .actuators
        .iter()
        .find(|a| a.role == ActuatorRole::Close)
        .map(|a| a.joints[0].0)
        .expect("a closing joint");
    let reference = reference("closed_grasp");
    let camera = preset(s, CameraPreset::Front);
    // Unturned, the comparison passes: what fails below is the joint alone.
    let same = golden::score(&picture(r, &s.snapshot, &s.taxels, &camera), &reference)
        .unwrap()
        .0;
    assert!(same >= MIN_SCORE, "unchanged scene scores {same}");
    for sign in [1.0f32, -1.0] {
        let turned = turn_joint(&s.snapshot, &f.hand, &s.joints, joint, sign * 1f32.to_radians());
        let (score, _) = golden::score(&picture(r, &turned, &s.taxels, &camera), &reference).unwrap();
        eprintln!(
            "joint '{}' {:+} degree: score {score:.6}",
            f.hand.joints[joint].name, sign
        );
        assert!(
            score < MIN_SCORE,
            "a 1-degree joint change scores {score}, passing the tolerance {MIN_SCORE}"
        );
    }
}

#[test]
fn a_one_degree_camera_change_fails_the_golden_check() {
    let Some(r) = renderer() else { return };
    if blessing() {
        return;
    }
    let s = shot(Moment::Closed);
    let reference = reference("closed_grasp");
    let base = preset(s, CameraPreset::Front);
    for (what, camera) in [
        (
            "azimuth +1",
            Camera {
                azimuth_deg: base.azimuth_deg + 1.0,
                ..base
            },
        ),
        (
            "elevation -1",
            Camera {
                elevation_deg: base.elevation_deg - 1.0,
                ..base
            },
        ),
    ] {
        let (score, _) = golden::score(&picture(r, &s.snapshot, &s.taxels, &camera), &reference).unwrap();
        eprintln!("camera {what} degree: score {score:.6}");
        assert!(
            score < MIN_SCORE,
            "a 1-degree camera change ({what}) scores {score}, passing {MIN_SCORE}"
        );
    }
}

#[test]
fn pixel_noise_passes_the_golden_check() {
    let Some(r) = renderer() else { return };
    if blessing() {
        return;
    }
    let s = shot(Moment::Closed);
    let reference = reference("closed_grasp");
    let clean = picture(r, &s.snapshot, &s.taxels, &preset(s, CameraPreset::Front));
    let mut noisy = clean.clone();
    // What another rasteriser gives: one level off on scattered pixels (every 97th, some 800
    // in all), far more than the 4 pixels Vulkan and GL differ by on this machine...
    for (i, p) in noisy.pixels_mut().enumerate() {
        if i % 97 == 0 {
            p.0[0] = p.0[0].saturating_add(1);
            p.0[1] = p.0[1].saturating_sub(1);
        }
    }
    // ... and a few edge pixels covered differently (16 levels off on 10 pixels).
    let mut edgy = clean.clone();
    for (i, p) in edgy.pixels_mut().enumerate() {
        if i % 7919 == 0 {
            p.0 = p.0.map(|c| c.saturating_add(16));
        }
    }
    let (edge_score, _) = golden::score(&edgy, &reference).unwrap();
    eprintln!("16 levels off on every 7919th pixel: score {edge_score:.6}");
    let (score, _) = golden::score(&noisy, &reference).unwrap();
    eprintln!("one-level noise on every 97th pixel: score {score:.6}");
    assert!(
        score >= MIN_SCORE,
        "rasteriser-sized noise scores {score}, failing {MIN_SCORE}"
    );
    assert!(
        edge_score >= MIN_SCORE,
        "a few odd edge pixels score {edge_score}, failing {MIN_SCORE}"
    );
}

#[test]
fn the_hand_is_drawn_from_its_visuals_and_links_without_one_by_their_collision_shapes() {
    // No adapter needed: this is the draw list.
    let f = fixture();
    let visual = scene::HandLook::visual(&f.hand).expect("the built-in hand's visuals");
    let collision = scene::HandLook::collision(&f.hand);
    let tris = |l: &scene::HandLook, b: usize| l.bodies[b].iter().map(|(m, _)| m.triangles.len()).sum::<usize>();
    // The Barrett palm's visual is a cylinder, its collision shape a box (12 triangles a box).
    let palm = f.hand.palm_body;
    assert_eq!(tris(&collision, palm), 12 * f.hand.bodies[palm].colliders.len());
    assert!(tris(&visual, palm) > tris(&collision, palm));
    // Every body is drawn by something.
    assert!((0..f.hand.bodies.len()).all(|b| tris(&visual, b) > 0));
}

#[test]
fn golden_closed_grasp_with_contacts_normals_and_friction_cones() {
    let Some(r) = renderer() else { return };
    let s = shot(Moment::Closed);
    let contacts = Contacts {
        contacts: &s.contacts,
        friction: &fixture().friction(),
    };
    assert!(
        contacts.per_link().len() >= 2,
        "the closed grasp touches with several links"
    );
    let f = fixture();
    let camera = preset(s, CameraPreset::Pads);
    let with = picture_of(r, f, &s.snapshot, &s.taxels, &camera, Draw::Contacts(&s.contacts));
    check("closed_grasp_contacts", &with);
    // The marks are what this picture adds: without them it is another picture.
    let without = picture_of(r, f, &s.snapshot, &s.taxels, &camera, Draw::Plain);
    let (score, _) = golden::score(&without, &with).unwrap();
    eprintln!("without the contacts: score {score:.6}");
    assert!(
        score < MIN_SCORE,
        "the contacts change the picture too little ({score})"
    );
}

#[test]
fn golden_mug_drawn_from_its_surface() {
    let Some(r) = renderer() else { return };
    let f = mug_fixture();
    let s = mug_shot();
    assert!(
        f.objects[f.scene.target].visual.is_some(),
        "a generated mug has a surface"
    );
    let camera = preset_of(f, s, CameraPreset::Front);
    let surface = picture_of(r, f, &s.snapshot, &s.taxels, &camera, Draw::Plain);
    check("mug_grasp", &surface);
    // Its convex pieces (a 14-sided wall, a handle of capsules) draw another outline: the
    // golden check must tell them apart.
    let pieces = picture_of(r, f, &s.snapshot, &s.taxels, &camera, Draw::Pieces);
    let (score, _) = golden::score(&pieces, &surface).unwrap();
    eprintln!("the mug by its convex pieces: score {score:.6}");
    assert!(
        score < MIN_SCORE,
        "the mug's pieces pass for its surface ({score}): is the surface drawn?"
    );
}

/// One level of noise on every 97th pixel, as in `pixel_noise_passes_the_golden_check`.
fn noisy(p: &RgbaImage) -> RgbaImage {
    let mut n = p.clone();
    for (i, px) in n.pixels_mut().enumerate() {
        if i % 97 == 0 {
            px.0[0] = px.0[0].saturating_add(1);
            px.0[1] = px.0[1].saturating_sub(1);
        }
    }
    n
}

#[test]
fn the_contact_and_mug_references_pass_noise_and_fail_a_one_degree_change() {
    let Some(r) = renderer() else { return };
    if blessing() {
        return;
    }
    let (f, s) = (fixture(), shot(Moment::Closed));
    let (m, ms) = (mug_fixture(), mug_shot());
    let contacts = Draw::Contacts(&s.contacts);
    for (name, fx, shot, camera, draw) in [
        ("closed_grasp_contacts", f, s, preset(s, CameraPreset::Pads), contacts),
        ("mug_grasp", m, ms, preset_of(m, ms, CameraPreset::Front), Draw::Plain),
    ] {
        let reference = reference(name);
        let clean = picture_of(r, fx, &shot.snapshot, &shot.taxels, &camera, draw);
        let (score, _) = golden::score(&noisy(&clean), &reference).unwrap();
        eprintln!("{name}, one-level noise: score {score:.6}");
        assert!(score >= MIN_SCORE, "{name}: rasteriser-sized noise scores {score}");
        let turned = Camera {
            azimuth_deg: camera.azimuth_deg + 1.0,
            ..camera
        };
        let (score, _) = golden::score(
            &picture_of(r, fx, &shot.snapshot, &shot.taxels, &turned, draw),
            &reference,
        )
        .unwrap();
        eprintln!("{name}, camera azimuth +1 degree: score {score:.6}");
        assert!(score < MIN_SCORE, "{name}: a 1-degree camera change scores {score}");
    }
    // The cones' half-angle opened by 1 degree.
    let camera = preset(s, CameraPreset::Pads);
    let friction: Vec<f32> = f
        .friction()
        .iter()
        .map(|mu| (mu.atan() + 1f32.to_radians()).tan())
        .collect();
    let max_kpa = colormap::pressure_scale(
        s.taxels.iter().copied().fold(0.0, f32::max),
        f.hand.skin.saturation_kpa as f32,
    );
    let pads = Pads {
        hand: &f.hand,
        layout: &f.layout,
        values: &s.taxels,
        max_kpa,
    };
    let look = scene::HandLook::visual(&f.hand).unwrap();
    let objects = ObjectLooks::of(&f.objects);
    let wider = Contacts {
        contacts: &s.contacts,
        friction: &friction,
    };
    let layers = Layers {
        hand: Some(&look),
        objects: Some(&objects),
        pads: Some(&pads),
        contacts: Some(&wider),
    };
    let list = scene::build(&s.snapshot, f.scene.target, &layers, &Default::default());
    let mut p = r.lock().unwrap().render(&list, &camera, SIZE).expect("render");
    legend::draw(&mut p, max_kpa);
    let (score, _) = golden::score(&p, &reference("closed_grasp_contacts")).unwrap();
    eprintln!("friction cones 1 degree wider: score {score:.6}");
    assert!(score < MIN_SCORE, "cones 1 degree wider score {score}");
}
