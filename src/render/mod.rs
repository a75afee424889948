//! The off-screen renderer (cargo feature `render`): a world snapshot becomes a draw list on the
//! CPU ([`scene`]), which wgpu draws into any colour view ([`gpu::ScenePipeline`]) — a window's
//! surface or an off-screen texture read back into a PNG ([`gpu::Offscreen`]). Rendering reads
//! a snapshot and never drives the world.
//!
//! Without a GPU, a software Vulkan driver (Mesa's lavapipe; Debian packages
//! `mesa-vulkan-drivers libvulkan1`) serves, and gives the same bytes run after run.
//!
//! ```no_run
//! # fn main() -> Result<(), grasplab::render::RenderError> {
//! use grasplab::render::{Renderer, camera::CameraPreset};
//! # let snapshot: grasplab::sim::world::Snapshot = todo!();
//! let mut r = Renderer::new()?;
//! let list = grasplab::render::scene::build(&snapshot, 0, &Default::default(), &Default::default());
//! let focus = grasplab::render::scene::focus(&snapshot, 0, None);
//! let picture = r.render(&list, &CameraPreset::Front.camera(&focus), [640, 480])?;
//! picture.save("grasp.png").map_err(|e| grasplab::render::RenderError::Io(e.to_string()))?;
//! # Ok(()) }
//! ```

pub mod camera;
pub mod colormap;
pub mod golden;
pub mod gpu;
pub mod legend;
pub mod moment;
pub mod scene;

pub use camera::{Camera, CameraPreset};
pub use gpu::{Gpu, Offscreen, ScenePipeline};
pub use image::RgbaImage;
pub use moment::{Captured, Moment, capture};
pub use scene::{Contacts, DrawList, Focus, HandLook, Layers, ObjectLooks, Pads, Style};

/// The packages that provide a software Vulkan driver on Debian and Ubuntu.
pub const SOFTWARE_DRIVER_PACKAGES: &str = "mesa-vulkan-drivers libvulkan1";

/// Why a picture could not be made.
#[derive(Debug, thiserror::Error)]
pub enum RenderError {
    /// No graphics adapter, not even a software one.
    #[error(
        "no graphics adapter found ({0}); on a machine without a GPU install the software Vulkan driver: \
         apt-get install {SOFTWARE_DRIVER_PACKAGES}"
    )]
    NoAdapter(String),
    /// The device could not be made, or reported an error.
    #[error("graphics device error: {0}")]
    Device(String),
    /// A picture size of zero or beyond the device.
    #[error("picture size {width}x{height} is not possible: each side must be 1 to {max} pixels")]
    Size {
        /// Requested width.
        width: u32,
        /// Requested height.
        height: u32,
        /// The device's largest side.
        max: u32,
    },
    /// Reading the picture back failed.
    #[error("reading the picture back failed: {0}")]
    Readback(String),
    /// Writing a file failed.
    #[error("{0}")]
    Io(String),
}

/// A device, the scene pipeline for off-screen pictures, and an off-screen target kept for
/// the last size asked for.
pub struct Renderer {
    /// The device.
    pub gpu: Gpu,
    pipeline: ScenePipeline,
    target: Option<Offscreen>,
}

impl Renderer {
    /// Find an adapter and build the pipeline.
    pub fn new() -> Result<Renderer, RenderError> {
        let gpu = Gpu::new()?;
        let pipeline = ScenePipeline::new(&gpu, gpu::OFFSCREEN_FORMAT);
        if let Some(e) = gpu.take_error() {
            return Err(RenderError::Device(e));
        }
        Ok(Renderer {
            gpu,
            pipeline,
            target: None,
        })
    }

    /// Upload `list` and draw it seen by `camera` into a picture of `size` (width, height).
    pub fn render(&mut self, list: &DrawList, camera: &Camera, size: [u32; 2]) -> Result<RgbaImage, RenderError> {
        self.upload(list);
        self.draw(camera, size)
    }

    /// Upload a draw list for the next [`Renderer::draw`] calls.
    pub fn upload(&mut self, list: &DrawList) {
        self.pipeline.upload(&self.gpu, list);
    }

    /// Draw the uploaded list seen by `camera` and read it back.
    pub fn draw(&mut self, camera: &Camera, size: [u32; 2]) -> Result<RgbaImage, RenderError> {
        if !camera.is_valid() {
            return Err(RenderError::Device(format!(
                "camera parameters out of range: {camera:?}"
            )));
        }
        if self.target.as_ref().is_none_or(|t| t.size() != size) {
            self.target = Some(Offscreen::new(&self.gpu, size)?);
        }
        let target = self.target.as_ref().expect("made above");
        let pixels = target.render(&self.gpu, &self.pipeline, camera)?;
        RgbaImage::from_raw(size[0], size[1], pixels)
            .ok_or_else(|| RenderError::Readback("the picture came back with the wrong size".into()))
    }
}

/// Write a picture as PNG.
pub fn save_png(picture: &RgbaImage, path: &std::path::Path) -> Result<(), RenderError> {
    picture
        .save_with_format(path, image::ImageFormat::Png)
        .map_err(|e| RenderError::Io(format!("cannot write {}: {e}", path.display())))
}
