//! The wgpu side: the device, the scene pipeline that draws a [`DrawList`] into any colour
//! view (a window's surface or an off-screen texture), and the off-screen target that reads
//! the picture back.

use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use super::RenderError;
use super::camera::Camera;
use super::colormap::linear;
use super::scene::{DrawList, Vertex};

/// The colour format of off-screen pictures: 8-bit sRGB, what PNGs hold.
pub const OFFSCREEN_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8UnormSrgb;
const DEPTH_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;
// Samples per pixel, where the adapter allows it (lavapipe does).
const MSAA: u32 = 4;

/// A device and its queue, with what the adapter is.
pub struct Gpu {
    /// The device.
    pub device: wgpu::Device,
    /// Its queue.
    pub queue: wgpu::Queue,
    /// The adapter's name, driver and backend, in words.
    pub adapter: String,
    /// How long finding the adapter and making the device took.
    pub setup_time: Duration,
    msaa: u32,
    handle: wgpu::Adapter,
    // Validation errors land here instead of in wgpu's default handler (which panics).
    error: Arc<Mutex<Option<String>>>,
}

impl Gpu {
    /// Find an adapter (Vulkan, then GL; a software one such as lavapipe counts) and make a
    /// device. No adapter is [`RenderError::NoAdapter`], whose message names the packages to
    /// install.
    pub fn new() -> Result<Gpu, RenderError> {
        let started = Instant::now();
        let instance = wgpu::Instance::new(Self::instance_descriptor(
            wgpu::InstanceDescriptor::new_without_display_handle_from_env(),
        ));
        Self::with_instance(&instance, None, started)
    }

    /// The backends this project uses (Vulkan, then GL) unless `WGPU_BACKEND` names others.
    pub fn instance_descriptor(mut desc: wgpu::InstanceDescriptor) -> wgpu::InstanceDescriptor {
        if std::env::var_os("WGPU_BACKEND").is_none() {
            desc.backends = wgpu::Backends::VULKAN | wgpu::Backends::GL;
        }
        desc
    }

    /// A device on an adapter of `instance` that can draw into `surface` (a window's), when
    /// one is given; `started` is when the set-up began, for [`Gpu::setup_time`].
    pub fn with_instance(
        instance: &wgpu::Instance,
        surface: Option<&wgpu::Surface<'_>>,
        started: Instant,
    ) -> Result<Gpu, RenderError> {
        let options = wgpu::RequestAdapterOptions {
            compatible_surface: surface,
            ..Default::default()
        };
        let adapter = pollster::block_on(instance.request_adapter(&options))
            .map_err(|e| RenderError::NoAdapter(e.to_string()))?;
        let info = adapter.get_info();
        let flags = adapter.get_texture_format_features(OFFSCREEN_FORMAT).flags;
        let depth_flags = adapter.get_texture_format_features(DEPTH_FORMAT).flags;
        let msaa = if flags.sample_count_supported(MSAA) && depth_flags.sample_count_supported(MSAA) {
            MSAA
        } else {
            1
        };
        let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
            label: Some("grasplab"),
            required_features: wgpu::Features::empty(),
            required_limits: wgpu::Limits::downlevel_defaults().using_resolution(adapter.limits()),
            experimental_features: wgpu::ExperimentalFeatures::disabled(),
            memory_hints: wgpu::MemoryHints::Performance,
            trace: wgpu::Trace::Off,
        }))
        .map_err(|e| RenderError::Device(e.to_string()))?;
        let error = Arc::new(Mutex::new(None));
        let sink = error.clone();
        device.on_uncaptured_error(Arc::new(move |e: wgpu::Error| {
            if let Ok(mut slot) = sink.lock() {
                slot.get_or_insert_with(|| e.to_string());
            }
        }));
        Ok(Gpu {
            device,
            queue,
            adapter: format!(
                "{} ({:?}, {:?}, {})",
                info.name, info.device_type, info.backend, info.driver_info
            ),
            setup_time: started.elapsed(),
            msaa,
            handle: adapter,
            error,
        })
    }

    /// The wgpu adapter (a window asks it which surface formats it offers).
    pub fn wgpu_adapter(&self) -> &wgpu::Adapter {
        &self.handle
    }

    /// Samples per pixel of the scene pipeline (4 where supported, else 1).
    pub fn sample_count(&self) -> u32 {
        self.msaa
    }

    /// The largest picture side, pixels: the device's limit, at most 8192 (a square of that
    /// takes about 2.4 GB with its multisampled attachments; larger ones would exhaust memory
    /// on the software adapter before the device refused them).
    pub fn max_side(&self) -> u32 {
        self.device.limits().max_texture_dimension_2d.min(8192)
    }

    /// A picture of `size` (width, height) is possible: each side 1 to [`Gpu::max_side`].
    pub fn check_size(&self, size: [u32; 2]) -> Result<(), RenderError> {
        let max = self.max_side();
        if size[0] == 0 || size[1] == 0 || size[0] > max || size[1] > max {
            return Err(RenderError::Size {
                width: size[0],
                height: size[1],
                max,
            });
        }
        Ok(())
    }

    /// The first validation error since the last call, if any.
    pub fn take_error(&self) -> Option<String> {
        self.error.lock().ok().and_then(|mut e| e.take())
    }
}

/// The lights and camera as the shader's uniform block.
#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct Globals {
    view_proj: [[f32; 4]; 4],
    eye: [f32; 4],
    key_dir: [f32; 4],
    fill_dir: [f32; 4],
    sky: [f32; 4],
    ground: [f32; 4],
}

/// The multisampled colour and depth attachments for one size and format: what a frame is drawn
/// into before it is resolved to the output view. A window keeps one per surface size.
pub struct FrameTargets {
    /// Size, pixels.
    pub size: [u32; 2],
    msaa_view: Option<wgpu::TextureView>,
    depth_view: wgpu::TextureView,
}

impl FrameTargets {
    /// Attachments of `size` for output views of `format`.
    pub fn new(gpu: &Gpu, size: [u32; 2], format: wgpu::TextureFormat) -> FrameTargets {
        let extent = wgpu::Extent3d {
            width: size[0],
            height: size[1],
            depth_or_array_layers: 1,
        };
        let texture = |label, format, samples| {
            gpu.device.create_texture(&wgpu::TextureDescriptor {
                label: Some(label),
                size: extent,
                mip_level_count: 1,
                sample_count: samples,
                dimension: wgpu::TextureDimension::D2,
                format,
                usage: wgpu::TextureUsages::RENDER_ATTACHMENT,
                view_formats: &[],
            })
        };
        let msaa_view = (gpu.msaa > 1)
            .then(|| texture("msaa colour", format, gpu.msaa).create_view(&wgpu::TextureViewDescriptor::default()));
        let depth_view = texture("depth", DEPTH_FORMAT, gpu.msaa).create_view(&wgpu::TextureViewDescriptor::default());
        FrameTargets {
            size,
            msaa_view,
            depth_view,
        }
    }
}

/// The scene pipeline: draws a [`DrawList`] seen by a [`Camera`] into any colour view of its
/// format. Vertex and index buffers are kept and grown as needed.
pub struct ScenePipeline {
    pipeline: wgpu::RenderPipeline,
    translucent: wgpu::RenderPipeline,
    globals: wgpu::Buffer,
    bind_group: wgpu::BindGroup,
    vertices: Option<(wgpu::Buffer, u64)>,
    indices: Option<(wgpu::Buffer, u64)>,
    ranges: (std::ops::Range<u32>, std::ops::Range<u32>),
    /// Background colour (sRGB).
    pub background: [f32; 3],
}

impl ScenePipeline {
    /// A pipeline drawing into views of `format`.
    pub fn new(gpu: &Gpu, format: wgpu::TextureFormat) -> ScenePipeline {
        let device = &gpu.device;
        let shader = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("scene.wgsl"),
            source: wgpu::ShaderSource::Wgsl(include_str!("../../shaders/scene.wgsl").into()),
        });
        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("globals"),
            entries: &[wgpu::BindGroupLayoutEntry {
                binding: 0,
                visibility: wgpu::ShaderStages::VERTEX_FRAGMENT,
                ty: wgpu::BindingType::Buffer {
                    ty: wgpu::BufferBindingType::Uniform,
                    has_dynamic_offset: false,
                    min_binding_size: None,
                },
                count: None,
            }],
        });
        let globals = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("globals"),
            size: std::mem::size_of::<Globals>() as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("globals"),
            layout: &layout,
            entries: &[wgpu::BindGroupEntry {
                binding: 0,
                resource: globals.as_entire_binding(),
            }],
        });
        let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("scene"),
            bind_group_layouts: &[Some(&layout)],
            immediate_size: 0,
        });
        let attributes = wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32x3, 2 => Float32x4, 3 => Float32x4];
        // Every mesh drawn is closed and wound counter-clockwise seen from outside (parry's
        // tessellations, the taxel quads), so back faces are culled: on the software rasteriser
        // that halves the cost of the floor slab, whose bottom covers the picture too (35 -> 18 ms
        // a frame, measured). Translucent: blended and without writing depth, so that what lies
        // behind it stays visible.
        let make = |label, translucent: bool| {
            device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
                label: Some(label),
                layout: Some(&pipeline_layout),
                vertex: wgpu::VertexState {
                    module: &shader,
                    entry_point: Some("vs_main"),
                    compilation_options: Default::default(),
                    buffers: &[Some(wgpu::VertexBufferLayout {
                        array_stride: std::mem::size_of::<Vertex>() as u64,
                        step_mode: wgpu::VertexStepMode::Vertex,
                        attributes: &attributes,
                    })],
                },
                primitive: wgpu::PrimitiveState {
                    cull_mode: Some(wgpu::Face::Back),
                    ..Default::default()
                },
                depth_stencil: Some(wgpu::DepthStencilState {
                    format: DEPTH_FORMAT,
                    depth_write_enabled: Some(!translucent),
                    depth_compare: Some(wgpu::CompareFunction::Less),
                    stencil: Default::default(),
                    bias: Default::default(),
                }),
                multisample: wgpu::MultisampleState {
                    count: gpu.msaa,
                    mask: !0,
                    alpha_to_coverage_enabled: false,
                },
                fragment: Some(wgpu::FragmentState {
                    module: &shader,
                    entry_point: Some("fs_main"),
                    compilation_options: Default::default(),
                    targets: &[Some(wgpu::ColorTargetState {
                        format,
                        blend: translucent.then_some(wgpu::BlendState::ALPHA_BLENDING),
                        write_mask: wgpu::ColorWrites::ALL,
                    })],
                }),
                multiview_mask: None,
                cache: None,
            })
        };
        let pipeline = make("scene", false);
        let translucent = make("scene, translucent", true);
        ScenePipeline {
            pipeline,
            translucent,
            globals,
            bind_group,
            vertices: None,
            indices: None,
            ranges: (0..0, 0..0),
            background: super::scene::Style::default().background,
        }
    }

    /// Upload a draw list (kept until the next upload).
    pub fn upload(&mut self, gpu: &Gpu, list: &DrawList) {
        let upload = |slot: &mut Option<(wgpu::Buffer, u64)>, bytes: &[u8], usage, label| {
            // write_buffer needs a multiple of 4 bytes, and an empty buffer is not allowed.
            let size = (bytes.len() as u64).max(4).next_multiple_of(4);
            if slot.as_ref().is_none_or(|(_, cap)| *cap < size) {
                let buffer = gpu.device.create_buffer(&wgpu::BufferDescriptor {
                    label: Some(label),
                    size: size.next_power_of_two(),
                    usage: usage | wgpu::BufferUsages::COPY_DST,
                    mapped_at_creation: false,
                });
                *slot = Some((buffer, size.next_power_of_two()));
            }
            if let Some((buffer, _)) = slot.as_ref()
                && !bytes.is_empty()
            {
                gpu.queue.write_buffer(buffer, 0, bytes);
            }
        };
        upload(
            &mut self.vertices,
            bytemuck::cast_slice(&list.vertices),
            wgpu::BufferUsages::VERTEX,
            "vertices",
        );
        upload(
            &mut self.indices,
            bytemuck::cast_slice(&list.indices),
            wgpu::BufferUsages::INDEX,
            "indices",
        );
        self.ranges = list.ranges();
    }

    /// Record drawing the uploaded list seen by `camera` into `output` (a view of this
    /// pipeline's format and of `targets`' size), cleared to the background first.
    pub fn encode(
        &self,
        gpu: &Gpu,
        encoder: &mut wgpu::CommandEncoder,
        targets: &FrameTargets,
        output: &wgpu::TextureView,
        camera: &Camera,
    ) {
        self.encode_in(gpu, encoder, targets, output, camera, None);
    }

    /// As [`ScenePipeline::encode`], with the scene drawn into `viewport` (x, y, width, height
    /// in pixels, inside the output) when one is given: a window's free area beside its panels.
    /// The whole output is cleared to the background.
    pub fn encode_in(
        &self,
        gpu: &Gpu,
        encoder: &mut wgpu::CommandEncoder,
        targets: &FrameTargets,
        output: &wgpu::TextureView,
        camera: &Camera,
        viewport: Option<[f32; 4]>,
    ) {
        let [vw, vh] = match viewport {
            Some([_, _, w, h]) => [w, h],
            None => [targets.size[0] as f32, targets.size[1] as f32],
        };
        let aspect = vw / vh.max(1.0);
        let eye = camera.eye();
        // Key light from the front-left and above, in the camera's frame so that every preset is
        // lit the same way; the fill from the other side, low.
        let view_dir = (camera.target - eye).normalize_or_zero();
        let right = view_dir
            .cross(rapier3d::math::Vector::Z)
            .normalize_or(rapier3d::math::Vector::X);
        let key = (-view_dir * 0.6 - right * 0.5 + rapier3d::math::Vector::Z * 0.9).normalize();
        let fill = (-view_dir * 0.4 + right * 0.8 + rapier3d::math::Vector::Z * 0.1).normalize();
        let sky = linear([0.58, 0.60, 0.64]);
        let ground = linear([0.30, 0.29, 0.28]);
        let globals = Globals {
            view_proj: camera.view_proj(aspect).to_cols_array_2d(),
            eye: [eye.x, eye.y, eye.z, 1.0],
            key_dir: [key.x, key.y, key.z, 0.0],
            fill_dir: [fill.x, fill.y, fill.z, 0.0],
            sky: [sky[0], sky[1], sky[2], 0.0],
            ground: [ground[0], ground[1], ground[2], 0.0],
        };
        gpu.queue.write_buffer(&self.globals, 0, bytemuck::bytes_of(&globals));
        let bg = linear(self.background);
        let (view, resolve_target) = match &targets.msaa_view {
            Some(msaa) => (msaa, Some(output)),
            None => (output, None),
        };
        let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("scene"),
            color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                view,
                depth_slice: None,
                resolve_target,
                ops: wgpu::Operations {
                    load: wgpu::LoadOp::Clear(wgpu::Color {
                        r: bg[0] as f64,
                        g: bg[1] as f64,
                        b: bg[2] as f64,
                        a: 1.0,
                    }),
                    // The multisampled samples are not needed once resolved.
                    store: if resolve_target.is_some() {
                        wgpu::StoreOp::Discard
                    } else {
                        wgpu::StoreOp::Store
                    },
                },
            })],
            depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                view: &targets.depth_view,
                depth_ops: Some(wgpu::Operations {
                    load: wgpu::LoadOp::Clear(1.0),
                    store: wgpu::StoreOp::Discard,
                }),
                stencil_ops: None,
            }),
            timestamp_writes: None,
            occlusion_query_set: None,
            multiview_mask: None,
        });
        if let Some([x, y, w, h]) = viewport {
            if w < 1.0 || h < 1.0 {
                return;
            }
            pass.set_viewport(x, y, w, h, 0.0, 1.0);
        }
        if let (Some((vb, _)), Some((ib, _))) = (&self.vertices, &self.indices) {
            pass.set_bind_group(0, &self.bind_group, &[]);
            pass.set_vertex_buffer(0, vb.slice(..));
            pass.set_index_buffer(ib.slice(..), wgpu::IndexFormat::Uint32);
            let (opaque, translucent) = self.ranges.clone();
            if !opaque.is_empty() {
                pass.set_pipeline(&self.pipeline);
                pass.draw_indexed(opaque, 0, 0..1);
            }
            if !translucent.is_empty() {
                pass.set_pipeline(&self.translucent);
                pass.draw_indexed(translucent, 0, 0..1);
            }
        }
    }
}

/// An off-screen picture: the output texture, its attachments and the buffer it is read back
/// through (rows padded to wgpu's 256-byte copy alignment).
pub struct Offscreen {
    targets: FrameTargets,
    texture: wgpu::Texture,
    view: wgpu::TextureView,
    readback: wgpu::Buffer,
    padded_row: u32,
}

impl Offscreen {
    /// A target of `size` pixels; a size of 0 or above the device's limit is an error.
    pub fn new(gpu: &Gpu, size: [u32; 2]) -> Result<Offscreen, RenderError> {
        gpu.check_size(size)?;
        let texture = gpu.device.create_texture(&wgpu::TextureDescriptor {
            label: Some("offscreen"),
            size: wgpu::Extent3d {
                width: size[0],
                height: size[1],
                depth_or_array_layers: 1,
            },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: OFFSCREEN_FORMAT,
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC,
            view_formats: &[],
        });
        let view = texture.create_view(&wgpu::TextureViewDescriptor::default());
        let padded_row = (size[0] * 4).next_multiple_of(wgpu::COPY_BYTES_PER_ROW_ALIGNMENT);
        let readback = gpu.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("readback"),
            size: padded_row as u64 * size[1] as u64,
            usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        Ok(Offscreen {
            targets: FrameTargets::new(gpu, size, OFFSCREEN_FORMAT),
            texture,
            view,
            readback,
            padded_row,
        })
    }

    /// Size, pixels.
    pub fn size(&self) -> [u32; 2] {
        self.targets.size
    }

    /// Draw the pipeline's uploaded list seen by `camera` and read it back: tightly packed
    /// RGBA8 (sRGB) rows, top row first.
    pub fn render(&self, gpu: &Gpu, pipeline: &ScenePipeline, camera: &Camera) -> Result<Vec<u8>, RenderError> {
        let [w, h] = self.targets.size;
        let mut encoder = gpu
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some("frame") });
        pipeline.encode(gpu, &mut encoder, &self.targets, &self.view, camera);
        submit_and_read(gpu, encoder, &self.texture, &self.readback, self.padded_row, [w, h])
    }
}

/// Read a 4-byte-per-pixel texture of `size` (made with `COPY_SRC`) back: tightly packed rows,
/// top row first, in the texture's own channel order.
pub fn read_texture(gpu: &Gpu, texture: &wgpu::Texture, size: [u32; 2]) -> Result<Vec<u8>, RenderError> {
    let padded_row = (size[0] * 4).next_multiple_of(wgpu::COPY_BYTES_PER_ROW_ALIGNMENT);
    let buffer = gpu.device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("readback"),
        size: padded_row as u64 * size[1] as u64,
        usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
        mapped_at_creation: false,
    });
    let encoder = gpu.device.create_command_encoder(&wgpu::CommandEncoderDescriptor {
        label: Some("readback"),
    });
    submit_and_read(gpu, encoder, texture, &buffer, padded_row, size)
}

/// Finish `encoder` with a copy of `texture` into `buffer` (rows of `padded_row` bytes), submit,
/// wait, and return the rows tightly packed.
fn submit_and_read(
    gpu: &Gpu,
    mut encoder: wgpu::CommandEncoder,
    texture: &wgpu::Texture,
    buffer: &wgpu::Buffer,
    padded_row: u32,
    [w, h]: [u32; 2],
) -> Result<Vec<u8>, RenderError> {
    encoder.copy_texture_to_buffer(
        wgpu::TexelCopyTextureInfo {
            texture,
            mip_level: 0,
            origin: wgpu::Origin3d::ZERO,
            aspect: wgpu::TextureAspect::All,
        },
        wgpu::TexelCopyBufferInfo {
            buffer,
            layout: wgpu::TexelCopyBufferLayout {
                offset: 0,
                bytes_per_row: Some(padded_row),
                rows_per_image: Some(h),
            },
        },
        wgpu::Extent3d {
            width: w,
            height: h,
            depth_or_array_layers: 1,
        },
    );
    gpu.queue.submit([encoder.finish()]);
    let (tx, rx) = std::sync::mpsc::channel();
    let slice = buffer.slice(..);
    slice.map_async(wgpu::MapMode::Read, move |r| {
        let _ = tx.send(r);
    });
    gpu.device
        .poll(wgpu::PollType::wait_indefinitely())
        .map_err(|e| RenderError::Readback(e.to_string()))?;
    rx.recv()
        .map_err(|e| RenderError::Readback(e.to_string()))?
        .map_err(|e| RenderError::Readback(e.to_string()))?;
    if let Some(e) = gpu.take_error() {
        buffer.unmap();
        return Err(RenderError::Device(e));
    }
    let mut pixels = Vec::with_capacity((w * h * 4) as usize);
    {
        let data = slice
            .get_mapped_range()
            .map_err(|e| RenderError::Readback(e.to_string()))?;
        for row in data.chunks_exact(padded_row as usize).take(h as usize) {
            pixels.extend_from_slice(&row[..(w * 4) as usize]);
        }
    }
    buffer.unmap();
    Ok(pixels)
}
