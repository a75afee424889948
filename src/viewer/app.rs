//! The window: winit's event loop, a wgpu surface on the renderer's device, the shared scene
//! pipeline drawing into the free area between the panels, egui on top. Each frame: scripted
//! actions, the panels, physics steps granted for the frame's time, the latest world drawn.

use std::path::PathBuf;
use std::sync::Arc;
use std::time::Instant;

use winit::application::ApplicationHandler;
use winit::event::WindowEvent;
use winit::event_loop::{ActiveEventLoop, EventLoop};
use winit::window::{Window, WindowId};

use super::panels::{self, PanelText, Views};
use super::player::{EpisodeJob, Job, Live, Player};
use super::state::{Action, Effect, Scripted, ViewerState};
use crate::assess::TrialReport;
use crate::episode::EpisodeResult;
use crate::episode::watch::StepLog;
use crate::experience::adjust::Experience;
use crate::model::builtin::{self, resolve_scene};
use crate::model::scene::Scene;
use crate::model::{HandModel, ObjectModel};
use crate::render::gpu::FrameTargets;
use crate::render::{
    CameraPreset, Gpu, HandLook, Layers, ObjectLooks, Pads, RenderError, ScenePipeline, colormap, scene,
};
use crate::stability::{FilterSettings, StabilityModel};
use crate::tactile::SkinLayout;

/// How the viewer runs.
pub struct Options {
    /// The scene to start from.
    pub scene: Scene,
    /// Which of its trials.
    pub trial: usize,
    /// A stability classifier for the live estimate (and the episodes' verdicts).
    pub model: Option<StabilityModel>,
    /// An experience database for the experience methods' adjustments.
    pub experience: Option<Experience>,
    /// Start in episode mode with this method and at most this many adjustments.
    pub episode: Option<(crate::episode::Method, usize)>,
    /// Window size, pixels.
    pub size: [u32; 2],
    /// Close after this many frames.
    pub frames: Option<u64>,
    /// Save the last frame here (with `frames`).
    pub screenshot: Option<PathBuf>,
    /// Scripted input. With a script (or `frames`) every frame counts as 1/60 s of playback
    /// and waits for its physics, so a scripted run is the same run every time.
    pub script: Vec<Scripted>,
}

/// What a viewer run did, for the command's last line and for tests.
#[derive(Clone, Debug, Default)]
pub struct Summary {
    /// Frames drawn.
    pub frames: u64,
    /// Mean frame time over the frames after the first, ms.
    pub mean_frame_ms: f64,
    /// The graphics adapter.
    pub adapter: String,
    /// Screenshots written.
    pub screenshots: Vec<PathBuf>,
    /// The shown trial's result, if it ended.
    pub finished: Option<TrialReport>,
    /// The shown episode's result, if it ended.
    pub episode: Option<EpisodeResult>,
    /// Physics steps of the shown trial.
    pub steps: usize,
}

/// Why the viewer could not run.
#[derive(Debug, thiserror::Error)]
pub enum ViewerError {
    /// No display to open a window on.
    #[error(
        "no display to open a window on ({0}); the viewer needs X11 (or XWayland). Without a screen run it \
         under a virtual display, `xvfb-run -a grasplab view ...`, or draw pictures with `grasplab render`"
    )]
    NoDisplay(String),
    /// The graphics side failed.
    #[error(transparent)]
    Render(#[from] RenderError),
    /// The scene or its models.
    #[error(transparent)]
    Scene(#[from] crate::Error),
    /// Writing a screenshot.
    #[error("{0}")]
    Io(String),
}

/// Open the window and run until it is closed (or `frames` have been drawn), starting from the
/// scene's `hand` and `objects` as [`resolve_scene`] loads them (the caller has them already).
pub fn run(options: Options, hand: HandModel, objects: Vec<ObjectModel>) -> Result<Summary, ViewerError> {
    if std::env::var_os("DISPLAY").is_none_or(|d| d.is_empty()) {
        return Err(ViewerError::NoDisplay("DISPLAY is not set".into()));
    }
    let event_loop = EventLoop::new().map_err(|e| ViewerError::NoDisplay(e.to_string()))?;
    let mut app = App::new(options, hand, objects);
    event_loop
        .run_app(&mut app)
        .map_err(|e| ViewerError::NoDisplay(e.to_string()))?;
    if let Some(e) = app.fatal.take() {
        return Err(e);
    }
    app.summary.steps = app.player.log_len();
    app.summary.finished = app.player.finished();
    app.summary.episode = app.player.episode();
    Ok(app.summary)
}

/// The device, surface and pipelines, made once the window exists.
struct Graphics {
    window: Arc<Window>,
    gpu: Gpu,
    surface: wgpu::Surface<'static>,
    config: wgpu::SurfaceConfiguration,
    targets: FrameTargets,
    pipeline: ScenePipeline,
    egui_renderer: egui_wgpu::Renderer,
    egui_state: egui_winit::State,
}

/// The models of the running trial and how they look.
struct Models {
    hand: Arc<HandModel>,
    objects: Arc<Vec<ObjectModel>>,
    layout: SkinLayout,
    look: HandLook,
    object_looks: ObjectLooks,
}

impl Models {
    fn new(hand: HandModel, objects: Vec<ObjectModel>) -> Models {
        let look = HandLook::visual(&hand).unwrap_or_else(|_| HandLook::collision(&hand));
        Models {
            layout: SkinLayout::new(&hand),
            object_looks: ObjectLooks::of(&objects),
            look,
            hand: Arc::new(hand),
            objects: Arc::new(objects),
        }
    }
}

struct App {
    options: Options,
    state: ViewerState,
    text: PanelText,
    player: Player,
    models: Models,
    model: Option<Arc<StabilityModel>>,
    experience: Option<Arc<Experience>>,
    gfx: Option<Graphics>,
    egui: egui::Context,
    live: Option<Live>,
    log: Vec<StepLog>,
    finished: Option<TrialReport>,
    episode: Option<EpisodeResult>,
    hands: Vec<&'static str>,
    objects: Vec<String>,
    frame: u64,
    last_frame: Option<Instant>,
    frame_ms: Vec<f64>,
    pending_shot: Option<PathBuf>,
    /// When the next frame is due when nothing moves (egui's request, or a slow status tick).
    next_redraw: Option<Instant>,
    summary: Summary,
    fatal: Option<ViewerError>,
}

/// Scripted runs advance 1/60 s of playback per frame, whatever the frame took.
const SCRIPTED_FRAME: f64 = 1.0 / 60.0;

impl App {
    fn new(mut options: Options, hand: HandModel, objects: Vec<ObjectModel>) -> App {
        let filter = options.model.as_ref().map_or(FilterSettings::PAPER_MEAN, |m| m.filter);
        let mut state = ViewerState::new(options.scene.clone(), options.trial, filter);
        if let Some((method, attempts)) = options.episode {
            state.mode = super::state::Mode {
                method: Some(method),
                attempts,
            };
            state.tuned_mode = state.mode;
        }
        let model = options.model.clone().map(Arc::new);
        let mut app = App {
            state,
            text: PanelText::default(),
            player: Player::new(),
            models: Models::new(hand, objects),
            model,
            experience: options.experience.take().map(Arc::new),
            gfx: None,
            egui: egui::Context::default(),
            live: None,
            log: Vec::new(),
            finished: None,
            episode: None,
            hands: builtin::HANDS.iter().map(|h| h.name).collect(),
            objects: builtin::object_names(),
            frame: 0,
            last_frame: None,
            frame_ms: Vec::new(),
            pending_shot: None,
            next_redraw: None,
            summary: Summary::default(),
            fatal: None,
            options,
        };
        app.start_trial();
        app
    }

    fn scripted(&self) -> bool {
        !self.options.script.is_empty() || self.options.frames.is_some()
    }

    fn start_trial(&mut self) {
        self.player.set_pause_at_phase(self.state.phase_by_phase);
        // A classifier made for another hand's features would read nonsense: left out.
        let layout = crate::stability::FeatureLayout::for_hand(&self.models.hand);
        let model = self.model.clone().filter(|m| {
            let fits = m.check_layout(&layout, std::path::Path::new("--stability")).is_ok();
            if !fits {
                self.state.status = format!(
                    "the classifier does not fit the {} hand: no estimate",
                    self.models.hand.name
                );
            }
            fits
        });
        self.player.start(Job {
            scene: self.state.active.clone(),
            hand: self.models.hand.clone(),
            objects: self.models.objects.clone(),
            trial: self.state.trial,
            model,
            episode: self.state.mode.method.map(|method| EpisodeJob {
                method,
                attempts: self.state.mode.attempts,
                experience: self.experience.clone(),
            }),
        });
        self.live = None;
        self.log.clear();
        self.finished = None;
        self.episode = None;
    }

    fn init_graphics(&mut self, event_loop: &ActiveEventLoop) -> Result<Graphics, ViewerError> {
        let [w, h] = self.options.size;
        let attributes = Window::default_attributes()
            .with_title("GraspLab viewer")
            .with_inner_size(winit::dpi::PhysicalSize::new(w, h));
        let window = Arc::new(
            event_loop
                .create_window(attributes)
                .map_err(|e| ViewerError::NoDisplay(e.to_string()))?,
        );
        // Keyboard input for the panels' fields (an X server without a window manager gives
        // no focus by itself).
        window.focus_window();
        let started = Instant::now();
        let desc = Gpu::instance_descriptor(wgpu::InstanceDescriptor::new_with_display_handle_from_env(Box::new(
            event_loop.owned_display_handle(),
        )));
        let instance = wgpu::Instance::new(desc);
        let surface = instance
            .create_surface(window.clone())
            .map_err(|e| RenderError::Device(format!("cannot draw into the window: {e}")))?;
        let gpu = Gpu::with_instance(&instance, Some(&surface), started)?;
        let size = window.inner_size();
        let caps = surface.get_capabilities(gpu.wgpu_adapter());
        let format = caps
            .formats
            .iter()
            .copied()
            .find(|f| f.is_srgb())
            .or_else(|| caps.formats.first().copied())
            .ok_or_else(|| RenderError::Device("the window offers no surface format".into()))?;
        let config = wgpu::SurfaceConfiguration {
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT,
            format,
            color_space: wgpu::SurfaceColorSpace::Auto,
            width: size.width.max(1),
            height: size.height.max(1),
            present_mode: wgpu::PresentMode::AutoVsync,
            desired_maximum_frame_latency: 2,
            alpha_mode: caps
                .alpha_modes
                .first()
                .copied()
                .unwrap_or(wgpu::CompositeAlphaMode::Auto),
            view_formats: vec![],
        };
        surface.configure(&gpu.device, &config);
        let pipeline = ScenePipeline::new(&gpu, format);
        let targets = FrameTargets::new(&gpu, [config.width, config.height], format);
        let egui_renderer = egui_wgpu::Renderer::new(&gpu.device, format, egui_wgpu::RendererOptions::PREDICTABLE);
        let egui_state = egui_winit::State::new(
            self.egui.clone(),
            egui::ViewportId::ROOT,
            &window,
            Some(window.scale_factor() as f32),
            None,
            Some(gpu.max_side() as usize),
        );
        if let Some(e) = gpu.take_error() {
            return Err(RenderError::Device(e).into());
        }
        self.summary.adapter = gpu.adapter.clone();
        Ok(Graphics {
            window,
            gpu,
            surface,
            config,
            targets,
            pipeline,
            egui_renderer,
            egui_state,
        })
    }

    /// Carry out one action from a person or the script.
    fn act(&mut self, action: &Action, event_loop: &ActiveEventLoop) {
        match action {
            Action::Step(n) => {
                self.player.hold();
                self.player.grant(*n);
            }
            Action::Pause => self.player.hold(),
            Action::PhaseByPhase(on) => self.player.set_pause_at_phase(*on),
            _ => {}
        }
        match self.state.apply(action, &self.models.hand) {
            Some(Effect::Restart { reload }) => {
                if reload {
                    match resolve_scene(&self.state.active) {
                        Ok((hand, objects)) => self.models = Models::new(hand, objects),
                        Err(e) => {
                            self.state.status = format!("cannot load the scene's models: {e}");
                            return;
                        }
                    }
                }
                self.start_trial();
                if self.state.status.is_empty() || self.state.status.contains("applies at reset") {
                    self.state.status = format!("trial {} restarted", self.state.trial);
                }
            }
            Some(Effect::Screenshot(path)) => self.pending_shot = Some(path),
            Some(Effect::Quit) => event_loop.exit(),
            None => {}
        }
    }

    fn redraw(&mut self, event_loop: &ActiveEventLoop) -> Result<(), ViewerError> {
        let now = Instant::now();
        let wall = self.last_frame.map_or(0.0, |t| (now - t).as_secs_f64());
        if self.last_frame.is_some() {
            self.frame_ms.push(wall * 1000.0);
        }
        self.last_frame = Some(now);
        // Scripted actions of this frame, then the physics for the frame's playback.
        let due: Vec<Action> = self
            .options
            .script
            .iter()
            .filter(|s| s.frame == self.frame)
            .map(|s| s.action.clone())
            .collect();
        for a in &due {
            self.act(a, event_loop);
        }
        let scripted = self.scripted();
        let steps = self.state.steps_for(if scripted { SCRIPTED_FRAME } else { wall });
        self.player.grant(steps);
        if scripted {
            self.player.wait_idle();
        }
        if self.player.take_paused_at_phase() {
            self.state.playing = false;
            self.state.status = "paused at a new phase".into();
        }
        if let Some(live) = self.player.take_live() {
            self.live = Some(live);
        }
        self.player.extend_log(&mut self.log);
        if self.finished.is_none() {
            self.finished = self.player.finished();
        }
        if self.episode.is_none() {
            self.episode = self.player.episode();
        }
        let error = self.player.error();
        let last_frame = self.options.frames.is_some_and(|n| self.frame + 1 >= n);
        if last_frame && let Some(p) = &self.options.screenshot {
            self.pending_shot = Some(p.clone());
        }

        let gfx = self.gfx.as_mut().expect("graphics made before the first redraw");
        let raw = gfx.egui_state.take_egui_input(&gfx.window);
        let fps = match self.frame_ms.len() {
            0 => 0.0,
            n => {
                let recent = &self.frame_ms[n.saturating_sub(30)..];
                1000.0 * recent.len() as f64 / recent.iter().sum::<f64>().max(1e-9)
            }
        };
        let views = Views {
            hand: &self.models.hand,
            layout: &self.models.layout,
            live: self.live.as_ref(),
            log: &self.log,
            finished: self.finished.as_ref(),
            episode: self.episode.as_ref(),
            classifier: self.model.is_some(),
            database: self.experience.is_some(),
            hands: &self.hands,
            objects: &self.objects,
            fps,
            adapter: &gfx.gpu.adapter,
            error: error.as_deref(),
        };
        let mut asked = Vec::new();
        let mut view_rect = egui::Rect::NOTHING;
        let (state, text) = (&self.state, &mut self.text);
        let mut output = self.egui.run_ui(raw, |ui| {
            let (a, r) = panels::show(ui, state, text, &views);
            asked = a;
            view_rect = r;
        });
        // Taken out at once: egui checks that every texture change is handled.
        let new_textures: Vec<_> = output.textures_delta.set.drain().collect();
        let freed: Vec<_> = output.textures_delta.free.drain().collect();
        let repaint = output
            .viewport_output
            .get(&egui::ViewportId::ROOT)
            .map_or(std::time::Duration::MAX, |v| v.repaint_delay);
        self.next_redraw = Instant::now().checked_add(repaint.min(std::time::Duration::from_millis(250)));
        gfx.egui_state
            .handle_platform_output(&gfx.window, output.platform_output);
        let ppp = output.pixels_per_point;
        let primitives = self.egui.tessellate(output.shapes, ppp);

        // The world as the latest step left it, framed on the grasp unless the camera was moved.
        if let Some(live) = &self.live {
            let peak = live.taxels.iter().copied().fold(0.0f32, f32::max);
            let pads = Pads {
                hand: &self.models.hand,
                layout: &self.models.layout,
                values: &live.taxels,
                max_kpa: colormap::pressure_scale(peak, self.models.hand.skin.saturation_kpa as f32),
            };
            let target = self.state.active.target;
            if !self.state.camera_moved {
                let focus = scene::focus(&live.snapshot, target, Some(&pads));
                self.state.camera = CameraPreset::Front.camera(&focus);
            }
            let layers = Layers {
                hand: Some(&self.models.look),
                objects: Some(&self.models.object_looks),
                pads: Some(&pads),
                contacts: None,
            };
            let list = scene::build(&live.snapshot, target, &layers, &Default::default());
            gfx.pipeline.upload(&gfx.gpu, &list);
        }
        let [w, h] = [gfx.config.width, gfx.config.height];
        let viewport = {
            let r = view_rect.intersect(egui::Rect::from_min_size(
                egui::Pos2::ZERO,
                egui::vec2(w as f32, h as f32) / ppp,
            ));
            let (x, y) = ((r.min.x * ppp).max(0.0), (r.min.y * ppp).max(0.0));
            let vw = (r.width() * ppp).min(w as f32 - x);
            let vh = (r.height() * ppp).min(h as f32 - y);
            [x.floor(), y.floor(), vw.floor().max(0.0), vh.floor().max(0.0)]
        };
        let screen = egui_wgpu::ScreenDescriptor {
            size_in_pixels: [w, h],
            pixels_per_point: ppp,
        };
        for (id, deltas) in &new_textures {
            for delta in deltas {
                gfx.egui_renderer
                    .update_texture(&gfx.gpu.device, &gfx.gpu.queue, *id, delta);
            }
        }
        let frame = match gfx.surface.get_current_texture() {
            wgpu::CurrentSurfaceTexture::Success(t) | wgpu::CurrentSurfaceTexture::Suboptimal(t) => Some(t),
            wgpu::CurrentSurfaceTexture::Outdated | wgpu::CurrentSurfaceTexture::Lost => {
                gfx.surface.configure(&gfx.gpu.device, &gfx.config);
                None
            }
            _ => None,
        };
        let camera = self.state.camera;
        if let Some(frame) = frame {
            let view = frame.texture.create_view(&wgpu::TextureViewDescriptor::default());
            draw(gfx, &view, &camera, viewport, &primitives, &screen);
            if let Some(path) = self.pending_shot.take() {
                match screenshot(gfx, &camera, viewport, &primitives, &screen, &path) {
                    Ok(()) => {
                        self.state.status = format!("screenshot saved to {}", path.display());
                        self.summary.screenshots.push(path);
                    }
                    Err(e) => {
                        self.state.status = format!("screenshot not saved: {e}");
                        if last_frame {
                            return Err(e);
                        }
                    }
                }
            }
            gfx.window.pre_present_notify();
            gfx.gpu.queue.present(frame);
        }
        for id in &freed {
            gfx.egui_renderer.free_texture(id);
        }
        if let Some(e) = gfx.gpu.take_error() {
            return Err(RenderError::Device(e).into());
        }
        for a in &asked {
            self.act(a, event_loop);
        }
        self.frame += 1;
        self.summary.frames = self.frame;
        let n = self.frame_ms.len().max(1) as f64;
        self.summary.mean_frame_ms = self.frame_ms.iter().sum::<f64>() / n;
        if last_frame {
            event_loop.exit();
        }
        Ok(())
    }
}

/// Record and submit one frame: the scene into the view rectangle, egui over the whole target.
fn draw(
    gfx: &mut Graphics,
    target: &wgpu::TextureView,
    camera: &crate::render::Camera,
    viewport: [f32; 4],
    primitives: &[egui::ClippedPrimitive],
    screen: &egui_wgpu::ScreenDescriptor,
) {
    let gpu = &gfx.gpu;
    let mut encoder = gpu.device.create_command_encoder(&wgpu::CommandEncoderDescriptor {
        label: Some("viewer frame"),
    });
    gfx.pipeline
        .encode_in(gpu, &mut encoder, &gfx.targets, target, camera, Some(viewport));
    let extra = gfx
        .egui_renderer
        .update_buffers(&gpu.device, &gpu.queue, &mut encoder, primitives, screen);
    {
        let pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("egui"),
            color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                view: target,
                depth_slice: None,
                resolve_target: None,
                ops: wgpu::Operations {
                    load: wgpu::LoadOp::Load,
                    store: wgpu::StoreOp::Store,
                },
            })],
            depth_stencil_attachment: None,
            timestamp_writes: None,
            occlusion_query_set: None,
            multiview_mask: None,
        });
        let mut pass = pass.forget_lifetime();
        gfx.egui_renderer.render(&mut pass, primitives, screen);
    }
    gpu.queue.submit(extra.into_iter().chain([encoder.finish()]));
}

/// The same frame drawn once more into a texture that can be read back, saved as PNG.
fn screenshot(
    gfx: &mut Graphics,
    camera: &crate::render::Camera,
    viewport: [f32; 4],
    primitives: &[egui::ClippedPrimitive],
    screen: &egui_wgpu::ScreenDescriptor,
    path: &std::path::Path,
) -> Result<(), ViewerError> {
    let [w, h] = [gfx.config.width, gfx.config.height];
    let format = gfx.config.format;
    let texture = gfx.gpu.device.create_texture(&wgpu::TextureDescriptor {
        label: Some("screenshot"),
        size: wgpu::Extent3d {
            width: w,
            height: h,
            depth_or_array_layers: 1,
        },
        mip_level_count: 1,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        format,
        usage: wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC,
        view_formats: &[],
    });
    let view = texture.create_view(&wgpu::TextureViewDescriptor::default());
    draw(gfx, &view, camera, viewport, primitives, screen);
    let mut pixels = crate::render::gpu::read_texture(&gfx.gpu, &texture, [w, h])?;
    if matches!(
        format,
        wgpu::TextureFormat::Bgra8Unorm | wgpu::TextureFormat::Bgra8UnormSrgb
    ) {
        for p in pixels.chunks_exact_mut(4) {
            p.swap(0, 2);
        }
    }
    for p in pixels.chunks_exact_mut(4) {
        p[3] = 255; // the window's alpha is not the picture's
    }
    let picture = image::RgbaImage::from_raw(w, h, pixels)
        .ok_or_else(|| ViewerError::Io("the screenshot came back with the wrong size".into()))?;
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(|e| ViewerError::Io(format!("cannot create {}: {e}", dir.display())))?;
    }
    crate::render::save_png(&picture, path)?;
    Ok(())
}

impl ApplicationHandler for App {
    fn resumed(&mut self, event_loop: &ActiveEventLoop) {
        if self.gfx.is_some() {
            return;
        }
        match self.init_graphics(event_loop) {
            Ok(g) => {
                g.window.request_redraw();
                self.gfx = Some(g);
            }
            Err(e) => {
                self.fatal = Some(e);
                event_loop.exit();
            }
        }
    }

    fn window_event(&mut self, event_loop: &ActiveEventLoop, _id: WindowId, event: WindowEvent) {
        let Some(gfx) = self.gfx.as_mut() else { return };
        if gfx.egui_state.on_window_event(&gfx.window, &event).repaint {
            gfx.window.request_redraw();
        }
        match event {
            WindowEvent::CloseRequested => event_loop.exit(),
            WindowEvent::Resized(size) if size.width > 0 && size.height > 0 => {
                gfx.config.width = size.width;
                gfx.config.height = size.height;
                gfx.surface.configure(&gfx.gpu.device, &gfx.config);
                gfx.targets = FrameTargets::new(&gfx.gpu, [size.width, size.height], gfx.config.format);
            }
            WindowEvent::RedrawRequested => {
                if let Err(e) = self.redraw(event_loop) {
                    self.fatal = Some(e);
                    event_loop.exit();
                }
            }
            _ => {}
        }
    }

    fn about_to_wait(&mut self, event_loop: &ActiveEventLoop) {
        let Some(g) = &self.gfx else { return };
        // Draw continuously while the picture changes (playing, or a script running); when it
        // stands still, only for input, egui's own requests and a slow tick for the status,
        // so that a paused viewer leaves the cores to other work.
        let moving = self.scripted() || (self.state.playing && self.finished.is_none() && self.episode.is_none());
        use winit::event_loop::ControlFlow;
        match self.next_redraw {
            Some(t) if !moving && t > Instant::now() => event_loop.set_control_flow(ControlFlow::WaitUntil(t)),
            _ => {
                event_loop.set_control_flow(ControlFlow::Wait);
                g.window.request_redraw();
            }
        }
    }
}
