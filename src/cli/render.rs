//! `grasplab render` and `grasplab bench render`: a trial run headless to a moment, drawn into a
//! PNG. Built without the `render` feature, both say so and exit 1.

use std::path::PathBuf;

/// When in the trial to take the picture.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum PhaseArg {
    /// The end of the approach: the open hand at the object.
    Approach,
    /// The end of the close: fingers on the object, pads lit.
    Closed,
    /// The end of the lift and hold.
    Lifted,
}

/// Camera presets.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum CameraArg {
    /// From the front (-y), a little above.
    Front,
    /// From the side (+x), a little above.
    Side,
    /// From above.
    Top,
    /// Close up on the hand.
    Hand,
    /// Closer still, on the loaded taxels.
    Pads,
}

/// Arguments of `grasplab render`.
#[derive(clap::Args)]
pub struct RenderArgs {
    /// Scene file (TOML); without one the built-in default scene.
    scene: Option<PathBuf>,
    /// The PNG to write.
    #[arg(long)]
    out: PathBuf,
    /// Which trial of the scene (its seed is derived from the scene's seed and this index, as in `run`).
    #[arg(long, default_value_t = 0)]
    trial: usize,
    /// The moment: the end of this phase.
    #[arg(long, value_enum, default_value = "closed")]
    phase: PhaseArg,
    /// The moment as a step count instead (1 is after the first step); overrides --phase.
    #[arg(long)]
    step: Option<usize>,
    /// Camera preset; --azimuth, --elevation, --distance, --fov and --look-at adjust it.
    #[arg(long, value_enum, default_value = "front")]
    camera: CameraArg,
    /// Camera angle about the vertical, degrees (0: from -y, 90: from +x).
    #[arg(long, allow_negative_numbers = true)]
    azimuth: Option<f32>,
    /// Camera angle above the horizontal, degrees.
    #[arg(long, allow_negative_numbers = true)]
    elevation: Option<f32>,
    /// Camera distance from the point looked at, m.
    #[arg(long)]
    distance: Option<f32>,
    /// Vertical field of view, degrees.
    #[arg(long)]
    fov: Option<f32>,
    /// The point looked at, lab frame: X,Y,Z in m.
    #[arg(long, allow_negative_numbers = true)]
    look_at: Option<String>,
    /// Picture size, WIDTHxHEIGHT pixels.
    #[arg(long, default_value = "640x480")]
    size: String,
    /// Top of the pressure colour scale, kPa (default: the largest reading, rounded up to 1, 2 or 5 x 10^n, at most the skin's saturation).
    #[arg(long)]
    max_kpa: Option<f32>,
    /// Leave out the pressure legend.
    #[arg(long)]
    no_legend: bool,
    /// Draw the hand's and objects' collision shapes instead of the hand's URDF <visual> geometry and the objects' meshes.
    #[arg(long)]
    collision: bool,
    /// Draw each hand link's contact with the object: the point, its normal into the object and its friction cone (half-angle atan(mu), mu the friction the solver used).
    #[arg(long)]
    contacts: bool,
    /// Hand: a built-in name or a URDF file (as for `run`).
    #[arg(long)]
    hand: Option<String>,
    /// Object to grasp: a built-in name or a mesh file (as for `run`).
    #[arg(long)]
    object: Option<String>,
    /// Seed of the run (as for `run`).
    #[arg(long)]
    seed: Option<u64>,
}

#[cfg(not(feature = "render"))]
const NO_FEATURE: &str = "this grasplab was built without the renderer: rebuild with `cargo build --release --features render` \
     (on a machine without a GPU also install the software Vulkan driver: apt-get install mesa-vulkan-drivers libvulkan1)";

/// `grasplab render`.
#[cfg(not(feature = "render"))]
pub fn render(_args: RenderArgs) -> anyhow::Result<()> {
    anyhow::bail!(NO_FEATURE)
}

/// `grasplab bench render`.
#[cfg(not(feature = "render"))]
pub fn bench(_out: &mut String) -> anyhow::Result<()> {
    anyhow::bail!(NO_FEATURE)
}

/// `grasplab run --screenshots DIR`.
#[cfg(not(feature = "render"))]
pub fn screenshots(
    _scene: &grasplab::model::scene::Scene,
    _hand: &grasplab::model::HandModel,
    _objects: &[grasplab::model::ObjectModel],
    _dir: &std::path::Path,
) -> anyhow::Result<()> {
    anyhow::bail!(NO_FEATURE)
}

#[cfg(feature = "viewer")]
pub use with_renderer::parse_size;
#[cfg(feature = "render")]
pub use with_renderer::{bench, render, screenshots};

#[cfg(feature = "render")]
mod with_renderer {
    use std::fmt::Write as _;
    use std::path::Path;
    use std::time::Instant;

    use anyhow::{Context, Result, bail};
    use grasplab::model::scene::Scene;
    use grasplab::model::{HandModel, ObjectModel};
    use grasplab::render::{
        self, Camera, CameraPreset, Contacts, HandLook, Layers, Moment, ObjectLooks, Pads, Renderer, colormap, legend,
        scene,
    };
    use grasplab::tactile::SkinLayout;
    use rapier3d::math::Vector;

    use super::{CameraArg, PhaseArg, RenderArgs};

    pub fn parse_size(s: &str) -> Result<[u32; 2]> {
        let bad = || anyhow::anyhow!("--size '{s}': expected WIDTHxHEIGHT, for example 640x480");
        let (w, h) = s.split_once(['x', 'X']).ok_or_else(bad)?;
        let w: u32 = w.trim().parse().map_err(|_| bad())?;
        let h: u32 = h.trim().parse().map_err(|_| bad())?;
        if w == 0 || h == 0 {
            bail!("--size '{s}': both sides must be at least 1 pixel");
        }
        Ok([w, h])
    }

    fn parse_point(s: &str) -> Result<Vector> {
        let v: Vec<f32> = s
            .split(',')
            .map(|c| c.trim().parse::<f32>())
            .collect::<Result<_, _>>()
            .map_err(|_| anyhow::anyhow!("--look-at '{s}': expected X,Y,Z in metres"))?;
        match v[..] {
            [x, y, z] if v.iter().all(|c| c.is_finite()) => Ok(Vector::new(x, y, z)),
            _ => bail!("--look-at '{s}': expected three finite numbers X,Y,Z"),
        }
    }

    fn load(args: &RenderArgs) -> Result<(Scene, HandModel, Vec<ObjectModel>)> {
        let scene = crate::cli::scene::scene_with(
            args.scene.as_deref(),
            args.hand.as_deref(),
            args.object.as_deref(),
            args.seed,
        )?;
        let (hand, objects) = crate::cli::scene::load_models(&scene)?;
        Ok((scene, hand, objects))
    }

    fn preset(c: CameraArg) -> CameraPreset {
        match c {
            CameraArg::Front => CameraPreset::Front,
            CameraArg::Side => CameraPreset::Side,
            CameraArg::Top => CameraPreset::Top,
            CameraArg::Hand => CameraPreset::Hand,
            CameraArg::Pads => CameraPreset::Pads,
        }
    }

    /// `grasplab render`.
    pub fn render(args: RenderArgs) -> Result<()> {
        let size = parse_size(&args.size)?;
        if let Some(k) = args.max_kpa
            && !(k.is_finite() && k > 0.0)
        {
            bail!("--max-kpa must be a positive number of kPa");
        }
        let (scene, hand, objects) = load(&args)?;
        let moment = match (args.step, args.phase) {
            (Some(0), _) => bail!("--step counts from 1 (the world after the first step)"),
            (Some(n), _) => Moment::Step(n),
            (None, PhaseArg::Approach) => Moment::Approach,
            (None, PhaseArg::Closed) => Moment::Closed,
            (None, PhaseArg::Lifted) => Moment::Lifted,
        };
        if args.trial >= scene.trials {
            eprintln!(
                "note: trial {} is beyond the scene's {} trials; it runs all the same, with its own seed",
                args.trial, scene.trials
            );
        }
        // The device and the hand's looks first: without them there is no point in simulating.
        let mut renderer = Renderer::new()?;
        let (look, object_looks) = if args.collision {
            (HandLook::collision(&hand), ObjectLooks::default())
        } else {
            (visual_look(&hand)?, ObjectLooks::of(&objects))
        };
        let layout = SkinLayout::new(&hand);
        let shot = render::capture(&scene, &hand, &objects, &layout, args.trial, moment).map_err(anyhow::Error::msg)?;
        let peak = shot.taxels.iter().copied().fold(0.0f32, f32::max);
        let max_kpa = args
            .max_kpa
            .unwrap_or_else(|| colormap::pressure_scale(peak, hand.skin.saturation_kpa as f32));
        let pads = Pads {
            hand: &hand,
            layout: &layout,
            values: &shot.taxels,
            max_kpa,
        };
        let focus = scene::focus(&shot.snapshot, scene.target, Some(&pads));
        let mut camera: Camera = preset(args.camera).camera(&focus);
        if let Some(a) = args.azimuth {
            camera.azimuth_deg = a;
        }
        if let Some(e) = args.elevation {
            camera.elevation_deg = e;
        }
        if let Some(d) = args.distance {
            camera.distance = d;
        }
        if let Some(f) = args.fov {
            camera.fov_y_deg = f;
        }
        if let Some(p) = &args.look_at {
            camera.target = parse_point(p)?;
        }
        if !camera.is_valid() {
            bail!("camera out of range: distance must be above 0.1 mm and --fov between 1 and 170 degrees");
        }
        let friction = friction(&scene, &objects);
        let contacts = Contacts {
            contacts: &shot.contacts,
            friction: &friction,
        };
        let layers = Layers {
            hand: Some(&look),
            objects: Some(&object_looks),
            pads: Some(&pads),
            contacts: args.contacts.then_some(&contacts),
        };
        let list = scene::build(&shot.snapshot, scene.target, &layers, &Default::default());
        let mut picture = renderer.render(&list, &camera, size)?;
        if !args.no_legend {
            legend::draw(&mut picture, max_kpa);
        }
        render::save_png(&picture, &args.out)?;
        println!(
            "wrote {} ({}x{}): trial {} at step {} ({}, t = {:.2} s; the trial ended {}), camera {} \
             (azimuth {:.1}, elevation {:.1}, distance {:.3} m), pads 0..{} kPa (peak {:.0}), {}",
            args.out.display(),
            size[0],
            size[1],
            args.trial,
            shot.step,
            shot.phase.name(),
            shot.time,
            shot.result.outcome.name(),
            preset(args.camera).name(),
            camera.azimuth_deg,
            camera.elevation_deg,
            camera.distance,
            max_kpa,
            peak,
            renderer.gpu.adapter
        );
        Ok(())
    }

    /// Per object, the friction the solver used between it and the hand (the quality code's).
    fn friction(scene: &Scene, objects: &[ObjectModel]) -> Vec<f32> {
        objects
            .iter()
            .map(|o| grasplab::assess::solver_friction(scene.physics.hand_friction, o))
            .collect()
    }

    /// `grasplab run --screenshots DIR`: every trial of the scene run once more with the skin
    /// in the loop (the same trials: they depend only on the scene and seed), and a 640x480
    /// picture from the front at the end of its approach, close and lift, as
    /// `trial_NNNN_approach.png`, `_closed.png`, `_lifted.png` (a phase the trial never reached has
    /// no picture).
    pub fn screenshots(scene: &Scene, hand: &HandModel, objects: &[ObjectModel], dir: &Path) -> Result<()> {
        std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
        let mut renderer = Renderer::new()?;
        let look = visual_look(hand)?;
        let object_looks = ObjectLooks::of(objects);
        let layout = SkinLayout::new(hand);
        let moments = [
            (Moment::Approach, "approach"),
            (Moment::Closed, "closed"),
            (Moment::Lifted, "lifted"),
        ];
        let which: Vec<Moment> = moments.iter().map(|m| m.0).collect();
        let mut written = 0;
        for i in 0..scene.trials {
            let (shots, _) = render::moment::capture_all(scene, hand, objects, &layout, i, &which);
            for (shot, (_, name)) in shots.iter().zip(moments) {
                let Some(shot) = shot else { continue };
                let peak = shot.taxels.iter().copied().fold(0.0f32, f32::max);
                let pads = Pads {
                    hand,
                    layout: &layout,
                    values: &shot.taxels,
                    max_kpa: colormap::pressure_scale(peak, hand.skin.saturation_kpa as f32),
                };
                let focus = scene::focus(&shot.snapshot, scene.target, Some(&pads));
                let layers = Layers {
                    hand: Some(&look),
                    objects: Some(&object_looks),
                    pads: Some(&pads),
                    contacts: None,
                };
                let list = scene::build(&shot.snapshot, scene.target, &layers, &Default::default());
                let mut picture = renderer.render(&list, &CameraPreset::Front.camera(&focus), [640, 480])?;
                legend::draw(&mut picture, pads.max_kpa);
                render::save_png(&picture, &dir.join(format!("trial_{i:04}_{name}.png")))?;
                written += 1;
            }
        }
        eprintln!("{written} screenshots written to {}", dir.display());
        Ok(())
    }

    /// `grasplab bench render`: device set-up, the first frame, then the steady-state frame
    /// (upload, draw, read back) at 640x480 on the default scene's closed grasp.
    pub fn bench(out: &mut String) -> Result<()> {
        let scene = Scene::default();
        let (hand, objects) = crate::cli::scene::load_models(&scene)?;
        let layout = SkinLayout::new(&hand);
        let shot = render::capture(&scene, &hand, &objects, &layout, 0, Moment::Closed).map_err(anyhow::Error::msg)?;

        let t = Instant::now();
        let mut renderer = Renderer::new()?;
        let setup_ms = t.elapsed().as_secs_f64() * 1000.0;
        let pads = Pads {
            hand: &hand,
            layout: &layout,
            values: &shot.taxels,
            max_kpa: colormap::pressure_scale(
                shot.taxels.iter().copied().fold(0.0, f32::max),
                hand.skin.saturation_kpa as f32,
            ),
        };
        let look = visual_look(&hand)?;
        let object_looks = ObjectLooks::of(&objects);
        let friction = friction(&scene, &objects);
        let contacts = Contacts {
            contacts: &shot.contacts,
            friction: &friction,
        };
        let mut layers = Layers {
            hand: Some(&look),
            objects: Some(&object_looks),
            pads: Some(&pads),
            contacts: None,
        };
        let mut build = Vec::new();
        let mut list = scene::DrawList::new();
        for _ in 0..20 {
            let t = Instant::now();
            list = scene::build(&shot.snapshot, scene.target, &layers, &Default::default());
            build.push(t.elapsed().as_secs_f64() * 1000.0);
        }
        layers.contacts = Some(&contacts);
        let with_contacts = scene::build(&shot.snapshot, scene.target, &layers, &Default::default());
        let camera = CameraPreset::Front.camera(&scene::focus(&shot.snapshot, scene.target, Some(&pads)));
        let size = [640, 480];
        let t = Instant::now();
        let first = renderer.render(&list, &camera, size).context("first frame")?;
        let first_ms = t.elapsed().as_secs_f64() * 1000.0;
        let mut frames = Vec::new();
        let mut same = true;
        for _ in 0..60 {
            let t = Instant::now();
            let p = renderer.render(&list, &camera, size)?;
            frames.push(t.elapsed().as_secs_f64() * 1000.0);
            same &= p.as_raw() == first.as_raw();
        }
        renderer.render(&with_contacts, &camera, size)?;
        let mut contact_frames = Vec::new();
        for _ in 0..60 {
            let t = Instant::now();
            renderer.render(&with_contacts, &camera, size)?;
            contact_frames.push(t.elapsed().as_secs_f64() * 1000.0);
        }
        let median = |v: &mut Vec<f64>| {
            v.sort_by(f64::total_cmp);
            v[v.len() / 2]
        };
        let (mb, mf, mc) = (median(&mut build), median(&mut frames), median(&mut contact_frames));
        let _ = writeln!(out, "adapter:                  {}", renderer.gpu.adapter);
        let _ = writeln!(
            out,
            "device set-up:            {setup_ms:.1} ms (adapter, device, pipeline and shader; once per process)"
        );
        let _ = writeln!(
            out,
            "draw list (CPU):          {mb:.2} ms median ({} triangles: tessellation and taxels)",
            list.triangles()
        );
        let _ = writeln!(
            out,
            "first frame:              {first_ms:.1} ms (targets made, driver caches filled)"
        );
        let _ = writeln!(
            out,
            "frame, 640x480, 4x MSAA:  {mf:.2} ms median (min {:.2}, max {:.2}; upload, draw, resolve, read back; {} frames)",
            frames[0],
            frames[frames.len() - 1],
            frames.len()
        );
        let _ = writeln!(
            out,
            "frame with --contacts:    {mc:.2} ms median ({} triangles, {} contacts drawn)",
            with_contacts.triangles(),
            contacts.per_link().len()
        );
        let _ = writeln!(
            out,
            "deterministic:            {}",
            if same {
                "every frame byte-identical to the first"
            } else {
                "NO: frames differ"
            }
        );
        Ok(())
    }

    /// The hand's visual look, each visual that cannot be drawn said on stderr.
    fn visual_look(hand: &HandModel) -> Result<HandLook> {
        let look = HandLook::visual(hand)?;
        for w in &look.warnings {
            eprintln!("warning: {w}");
        }
        Ok(look)
    }
}
