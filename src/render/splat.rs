//! The headless wgpu device and the splatting stage (`shaders/splat.wgsl`): particles drawn as
//! discs of their true radius into a pixel buffer by compute passes, read back to the host.

use std::sync::mpsc;

use bytemuck::{Pod, Zeroable};

/// Uniforms, mirrored from `Params` in `shaders/splat.wgsl`.
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
struct Params {
    width: u32,
    height: u32,
    n: u32,
    mode: u32,
    vmin: f32,
    vmax: f32,
    background: u32,
    tiles_per_side: u32,
    pixel_area: f32,
    groups_x: u32,
    pixel_groups_x: u32,
    wall: u32,
}

/// One particle in pixel units, mirrored from `Particle` in the shader.
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable, PartialEq)]
pub struct GpuParticle {
    pub x: f32,
    pub y: f32,
    pub r: f32,
    pub value: f32,
}

/// Where a frame's splat inputs are.
#[derive(Clone, Copy)]
pub enum Splat<'a> {
    Host(&'a [GpuParticle]),
    /// Written on this renderer's device by the solver (the same device, so no copy).
    Device(&'a crate::device::DeviceSplat),
}

/// How pixels get their value.
#[derive(Clone, Copy, Debug)]
pub enum Shade {
    /// `lut[value]`.
    Categorical,
    /// `lut` over [vmin, vmax].
    Map { vmin: f32, vmax: f32 },
    /// value / (pixels of the particle · pixel area), as f32 bits: integrates to the value.
    Density { pixel_area: f32 },
}

/// A headless device with the splatting pipelines.
pub struct Gpu {
    device: wgpu::Device,
    queue: wgpu::Queue,
    pub adapter: String,
    layout: wgpu::BindGroupLayout,
    splat: wgpu::ComputePipeline,
    count: wgpu::ComputePipeline,
    shade: wgpu::ComputePipeline,
    max_buffer: u64,
    /// Pixel and particle buffers of the last frame, reused while they are large enough.
    cache: std::sync::Mutex<Option<Buffers>>,
}

struct Buffers {
    pixels: u64,
    particles: u64,
    particles_buf: wgpu::Buffer,
    keys: wgpu::Buffer,
    counts: wgpu::Buffer,
    out: wgpu::Buffer,
    staging: wgpu::Buffer,
}

pub use crate::device::no_adapter_help;

impl Gpu {
    /// Opens the device (`crate::device::open`) and builds the splatting pipelines.
    pub fn new() -> Result<Gpu, String> {
        Ok(Gpu::on(crate::device::open(
            "he4sph render",
            wgpu::Features::empty(),
        )?))
    }

    /// The splatting pipelines on a device already open (the GPU solver's).
    pub fn on(d: crate::device::Device) -> Gpu {
        let (adapter, max_buffer) = (d.describe(), d.max_storage_buffer());
        let (device, queue) = (d.device, d.queue);
        let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("splat.wgsl"),
            source: wgpu::ShaderSource::Wgsl(include_str!("../../shaders/splat.wgsl").into()),
        });
        let ro = wgpu::BufferBindingType::Storage { read_only: true };
        let rw = wgpu::BufferBindingType::Storage { read_only: false };
        let (layout, pl) = crate::device::compute_layout(
            &device,
            "splat",
            &[wgpu::BufferBindingType::Uniform, ro, rw, rw, rw, ro],
        );
        let pipeline = |entry: &str| crate::device::compute_pipeline(&device, &pl, &module, entry);
        let (splat, count, shade) = (pipeline("splat"), pipeline("count"), pipeline("shade"));
        Gpu {
            adapter,
            max_buffer,
            device,
            queue,
            layout,
            splat,
            count,
            shade,
            cache: std::sync::Mutex::new(None),
        }
    }

    fn buffers(&self, pixels: u64, particles: u64) -> Buffers {
        let d = &self.device;
        let empty = |label: &str, size: u64, usage: wgpu::BufferUsages| {
            d.create_buffer(&wgpu::BufferDescriptor {
                label: Some(label),
                size,
                usage,
                mapped_at_creation: false,
            })
        };
        let storage = wgpu::BufferUsages::STORAGE;
        let dst = wgpu::BufferUsages::COPY_DST;
        Buffers {
            pixels,
            particles,
            particles_buf: empty("particles", particles * 16, storage | dst),
            keys: empty("keys", pixels * 4, storage | dst),
            counts: empty("counts", particles * 4, storage | dst),
            out: empty("out", pixels * 4, storage | wgpu::BufferUsages::COPY_SRC),
            staging: empty("staging", pixels * 4, wgpu::BufferUsages::MAP_READ | dst),
        }
    }

    /// Draws `particles` into a `width`×`height` image; returns one word per pixel (packed RGBA8,
    /// or f32 bits for `Shade::Density`), row-major from the top-left.
    pub fn draw(
        &self,
        width: u32,
        height: u32,
        particles: &[GpuParticle],
        shade: Shade,
        lut: &[u32; 256],
        background: u32,
    ) -> Result<Vec<u32>, String> {
        self.draw_from(
            width,
            height,
            Splat::Host(particles),
            shade,
            lut,
            background,
        )
    }

    /// As [`Gpu::draw`], from splat inputs on the host or already on this device (written there
    /// by the solver, `crate::device::DeviceFrames`).
    pub fn draw_from(
        &self,
        width: u32,
        height: u32,
        particles: Splat,
        shade: Shade,
        lut: &[u32; 256],
        background: u32,
    ) -> Result<Vec<u32>, String> {
        let (count, rmax) = match particles {
            Splat::Host(p) => (p.len(), p.iter().map(|p| p.r).fold(0.0f32, f32::max)),
            Splat::Device(d) => (d.n as usize, d.rmax),
        };
        let pixels = width as u64 * height as u64;
        if pixels == 0 {
            return Err("a frame needs at least one pixel".into());
        }
        if pixels * 4 > self.max_buffer || count as u64 * 16 > self.max_buffer {
            return Err(format!(
                "a {width}×{height} frame of {count} particles exceeds the adapter's buffer limit of {} MiB",
                self.max_buffer >> 20
            ));
        }
        if count >= 1 << 24 {
            return Err("the renderer draws at most 16.7 million particles".into());
        }
        let tiles_per_side = ((2.0 * rmax + 2.0) / 32.0).ceil().max(1.0) as u32;
        if tiles_per_side * tiles_per_side > 65535 {
            return Err(format!("a disc radius of {rmax} px is too large to draw"));
        }
        let groups = (count as u32).div_ceil(64).max(1);
        let gx = groups.min(65535);
        let gy = groups.div_ceil(gx);
        let pgroups = (pixels as u32).div_ceil(256);
        let pgx = pgroups.min(65535);
        let pgy = pgroups.div_ceil(pgx);
        let (mode, vmin, vmax, pixel_area) = match shade {
            Shade::Categorical => (0, 0.0, 1.0, 1.0),
            Shade::Map { vmin, vmax } => (1, vmin, vmax, 1.0),
            Shade::Density { pixel_area } => (2, 0.0, 1.0, pixel_area),
        };
        let params = Params {
            width,
            height,
            n: count as u32,
            mode,
            vmin,
            vmax,
            background,
            tiles_per_side,
            pixel_area,
            groups_x: gx,
            pixel_groups_x: pgx,
            wall: super::colormap::pack(crate::colour::WALL),
        };
        use wgpu::util::DeviceExt;
        let d = &self.device;
        let init = |label: &str, bytes: &[u8], usage: wgpu::BufferUsages| {
            d.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some(label),
                contents: bytes,
                usage,
            })
        };
        let storage = wgpu::BufferUsages::STORAGE;
        let params_buf = init(
            "params",
            bytemuck::bytes_of(&params),
            wgpu::BufferUsages::UNIFORM,
        );
        let lut_buf = init("lut", bytemuck::cast_slice(lut), storage);
        let mut cache = self
            .cache
            .lock()
            .map_err(|_| "renderer state poisoned".to_string())?;
        let np = count.max(1) as u64;
        if !cache
            .as_ref()
            .is_some_and(|b| b.pixels == pixels && b.particles >= np)
        {
            *cache = Some(self.buffers(pixels, np.next_power_of_two()));
        }
        let bufs = cache.as_ref().expect("just set");
        if let Splat::Host(p) = particles {
            if !p.is_empty() {
                self.queue
                    .write_buffer(&bufs.particles_buf, 0, bytemuck::cast_slice(p));
            }
        }
        let (particles_buf, keys, counts, out, staging) = (
            match particles {
                Splat::Host(_) => &bufs.particles_buf,
                Splat::Device(d) => &d.buffer,
            },
            &bufs.keys,
            &bufs.counts,
            &bufs.out,
            &bufs.staging,
        );
        let bind = d.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("splat"),
            layout: &self.layout,
            entries: &[
                (0, &params_buf),
                (1, particles_buf),
                (2, keys),
                (3, counts),
                (4, out),
                (5, &lut_buf),
            ]
            .map(|(binding, b)| wgpu::BindGroupEntry {
                binding,
                resource: b.as_entire_binding(),
            }),
        });
        let mut enc = d.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: None });
        enc.clear_buffer(keys, 0, None);
        enc.clear_buffer(counts, 0, None);
        {
            let mut pass = enc.begin_compute_pass(&wgpu::ComputePassDescriptor {
                label: Some("splat"),
                timestamp_writes: None,
            });
            pass.set_bind_group(0, &bind, &[]);
            if count > 0 {
                pass.set_pipeline(&self.splat);
                pass.dispatch_workgroups(gx, gy, tiles_per_side * tiles_per_side);
            }
            if mode == 2 {
                pass.set_pipeline(&self.count);
                pass.dispatch_workgroups(pgx, pgy, 1);
            }
            pass.set_pipeline(&self.shade);
            pass.dispatch_workgroups(pgx, pgy, 1);
        }
        enc.copy_buffer_to_buffer(out, 0, staging, 0, pixels * 4);
        self.queue.submit([enc.finish()]);
        let (tx, rx) = mpsc::channel();
        staging.map_async(wgpu::MapMode::Read, .., move |r| {
            let _ = tx.send(r);
        });
        self.device
            .poll(wgpu::PollType::wait_indefinitely())
            .map_err(|e| format!("the GPU did not finish the frame: {e}"))?;
        rx.recv()
            .map_err(|e| e.to_string())?
            .map_err(|e| format!("reading the frame back failed: {e}"))?;
        let view = staging
            .get_mapped_range(..)
            .map_err(|e| format!("reading the frame back failed: {e}"))?;
        let words: Vec<u32> = bytemuck::cast_slice(&view).to_vec();
        drop(view);
        staging.unmap();
        Ok(words)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The shader parses and validates without a device (naga, as wgpu does), and its structs
    /// have the sizes of their Rust mirrors.
    #[test]
    fn shader_validates_and_mirrors_match() {
        use wgpu::naga;
        let src = include_str!("../../shaders/splat.wgsl");
        let module = naga::front::wgsl::parse_str(src).expect("splat.wgsl parses");
        naga::valid::Validator::new(
            naga::valid::ValidationFlags::all(),
            naga::valid::Capabilities::empty(),
        )
        .validate(&module)
        .expect("splat.wgsl validates");
        let size_of = |name: &str| {
            let (h, _) = module
                .types
                .iter()
                .find(|(_, t)| t.name.as_deref() == Some(name))
                .unwrap_or_else(|| panic!("struct {name} in splat.wgsl"));
            module.types[h].inner.size(module.to_ctx()) as usize
        };
        assert_eq!(size_of("Params"), std::mem::size_of::<Params>());
        assert_eq!(size_of("Particle"), std::mem::size_of::<GpuParticle>());
        for entry in ["splat", "count", "shade"] {
            assert!(
                module.entry_points.iter().any(|e| e.name == entry),
                "{entry}"
            );
        }
    }
}
