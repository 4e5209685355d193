//! Frames from the solver's own buffers (`shaders/sph/frames.wgsl`): the splat inputs of a frame
//! written on the device at each particle's id, so the renderer, on the same device, draws them
//! without the state crossing to the host. Only 16 bytes come back (the largest disc radius and
//! the fluid's value range, which the splat's tiling and the colour scale need).

use bytemuck::{Pod, Zeroable};

use super::{groups, kernels, map_words, Access, Buffers, Kernel, WG};
use crate::device::{DeviceSplat, SplatRequest, SplatValue};

/// The shader of this stage.
pub const SHADER: &str = include_str!("../../../shaders/sph/frames.wgsl");

/// Uniforms, mirrored from `Frame` in `shaders/sph/frames.wgsl`.
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
pub struct Frame {
    pub n: u32,
    pub mode: u32,
    pub sentinel: f32,
    pub radius_factor: f32,
    pub ox: f32,
    pub oy: f32,
    pub inv_cpp: f32,
    pub spin: f32,
}

/// The stage's buffers and its kernel.
pub(super) struct Splatter {
    uniform: wgpu::Buffer,
    slots: wgpu::Buffer,
    out: wgpu::Buffer,
    stats: wgpu::Buffer,
    stats_read: wgpu::Buffer,
    kernel: Kernel,
}

impl Splatter {
    /// Device bytes the stage allocates for `n` particles.
    pub(super) fn bytes(n: usize) -> u64 {
        let r = |b: u64| b.max(16).next_multiple_of(16);
        let n = n as u64;
        r(std::mem::size_of::<Frame>() as u64) + r(n * 4) + r(n * 16) + 2 * 16
    }

    /// Over the solver's buffers `b` of `n` particles.
    pub(super) fn new(d: &wgpu::Device, b: &Buffers, n: usize) -> Splatter {
        use wgpu::BufferUsages as U;
        let buf = |label: &str, size: u64, usage: U| {
            d.create_buffer(&wgpu::BufferDescriptor {
                label: Some(label),
                size: size.max(16).next_multiple_of(16),
                usage,
                mapped_at_creation: false,
            })
        };
        let n = n as u64;
        let uniform = buf(
            "frame",
            std::mem::size_of::<Frame>() as u64,
            U::UNIFORM | U::COPY_DST,
        );
        let slots = buf("frame slots", n * 4, U::STORAGE | U::COPY_DST);
        let out = buf("frame particles", n * 16, U::STORAGE | U::COPY_SRC);
        let stats = buf("frame stats", 16, U::STORAGE | U::COPY_DST | U::COPY_SRC);
        let stats_read = buf("frame stats read", 16, U::MAP_READ | U::COPY_DST);
        use Access::{Read as R, Uniform as Un, Write as W};
        let [kernel] = kernels(
            d,
            "frames.wgsl",
            SHADER,
            &[
                (&uniform, Un),
                (&b.pv, R),
                (&b.attr, R),
                (&b.dens, R),
                (&b.pres, R),
                (&slots, R),
                (&out, W),
                (&stats, W),
            ],
            ["particles"],
        );
        Splatter {
            uniform,
            slots,
            out,
            stats,
            stats_read,
            kernel,
        }
    }

    /// Writes the splat inputs of `r` for the `n` particles now on the device.
    pub(super) fn splat(
        &self,
        dev: &crate::device::Device,
        n: usize,
        r: &SplatRequest,
    ) -> Result<DeviceSplat, String> {
        let (mode, spin) = match &r.value {
            SplatValue::Species => (0, 0.0),
            SplatValue::Speed => (1, 0.0),
            SplatValue::Spin(s) => (2, *s),
            SplatValue::Pressure => (3, 0.0),
            SplatValue::Circulation(s) => (4, *s),
            SplatValue::Slots(slots) => {
                if slots.len() != n {
                    return Err(format!("{} colour slots for {n} particles", slots.len()));
                }
                dev.queue
                    .write_buffer(&self.slots, 0, bytemuck::cast_slice(slots));
                (5, 0.0)
            }
        };
        let f = Frame {
            n: n as u32,
            mode,
            sentinel: r.wall_sentinel,
            radius_factor: r.radius_factor as f32,
            ox: r.origin.0 as f32,
            oy: r.origin.1 as f32,
            inv_cpp: (1.0 / r.cm_per_pixel) as f32,
            spin: spin as f32,
        };
        let q = &dev.queue;
        q.write_buffer(&self.uniform, 0, bytemuck::bytes_of(&f));
        q.write_buffer(
            &self.stats,
            0,
            bytemuck::cast_slice(&[0u32, u32::MAX, 0, 0]),
        );
        let mut enc = dev
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("frame particles"),
            });
        {
            let mut pass = enc.begin_compute_pass(&wgpu::ComputePassDescriptor {
                label: Some("frame particles"),
                timestamp_writes: None,
            });
            pass.set_pipeline(&self.kernel.pipeline);
            pass.set_bind_group(0, &self.kernel.bind, &[]);
            let (x, y) = groups(n as u32, WG);
            pass.dispatch_workgroups(x, y, 1);
        }
        enc.copy_buffer_to_buffer(&self.stats, 0, &self.stats_read, 0, 16);
        q.submit([enc.finish()]);
        let w = map_words(&dev.device, &self.stats_read)?;
        let (lo, hi) = if w[1] <= w[2] {
            (value_of(w[1]), value_of(w[2]))
        } else {
            (0.0, 0.0)
        };
        Ok(DeviceSplat {
            buffer: self.out.clone(),
            n: n as u32,
            rmax: f32::from_bits(w[0]),
            lo,
            hi,
        })
    }
}

/// The float an order key of frames.wgsl encodes.
fn value_of(key: u32) -> f64 {
    let bits = if key & 0x8000_0000 != 0 {
        key & 0x7FFF_FFFF
    } else {
        !key
    };
    f32::from_bits(bits) as f64
}

#[cfg(test)]
mod tests {
    use super::*;

    fn key(f: f32) -> u32 {
        let b = f.to_bits();
        if b & 0x8000_0000 != 0 {
            !b
        } else {
            b | 0x8000_0000
        }
    }

    /// The keys of the shader sort as the floats do, and decode to them.
    #[test]
    fn order_keys_sort_and_decode() {
        let v = [-3.5e6f32, -1.0, -1e-30, 0.0, 1e-30, 2.0, 7.25e8];
        for w in v.windows(2) {
            assert!(key(w[0]) < key(w[1]), "{w:?}");
        }
        for x in v {
            assert_eq!(value_of(key(x)), x as f64);
        }
    }

    /// The shader validates and `Frame` matches its mirror.
    #[test]
    fn shader_validates_and_frame_mirrors() {
        use wgpu::naga;
        let module = naga::front::wgsl::parse_str(SHADER).expect("frames.wgsl parses");
        naga::valid::Validator::new(
            naga::valid::ValidationFlags::all(),
            naga::valid::Capabilities::empty(),
        )
        .validate(&module)
        .expect("frames.wgsl validates");
        let (_, ty) = module
            .types
            .iter()
            .find(|(_, t)| t.name.as_deref() == Some("Frame"))
            .expect("Frame");
        assert_eq!(
            ty.inner.size(module.to_ctx()) as usize,
            std::mem::size_of::<Frame>()
        );
    }
}
