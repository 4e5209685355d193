//! The headless wgpu device: one way to open an adapter and a device with the adapter's own
//! limits, used by the renderer now and by the GPU solver when it lands (issue 11), so that both
//! pick adapters, report them and explain a missing one alike.

/// An open device and what the adapter is. Clones share the device and its queue (the GPU solver
/// hands its own to the renderer, so that frames are drawn on the device the solver runs on).
#[derive(Clone)]
pub struct Device {
    pub device: wgpu::Device,
    pub queue: wgpu::Queue,
    /// The adapter's own limits, which the device was opened with (wgpu's defaults cap storage
    /// buffers at 128–256 MiB).
    pub limits: wgpu::Limits,
    pub info: wgpu::AdapterInfo,
    /// The features the device was opened with.
    pub features: wgpu::Features,
}

impl Device {
    /// "NAME (BACKEND, TYPE)", for manifests and progress lines.
    pub fn describe(&self) -> String {
        format!(
            "{} ({:?}, {:?})",
            self.info.name, self.info.backend, self.info.device_type
        )
    }

    /// A software adapter (Mesa lavapipe or llvmpipe, WARP): it runs compute on the CPU cores.
    pub fn is_software(&self) -> bool {
        self.info.device_type == wgpu::DeviceType::Cpu
    }

    /// The largest storage buffer a binding may hold (bytes).
    pub fn max_storage_buffer(&self) -> u64 {
        self.limits
            .max_storage_buffer_binding_size
            .min(self.limits.max_buffer_size)
    }
}

/// Why no device could be opened, with how to fix it.
pub fn no_adapter_help(detail: &str) -> String {
    format!(
        "no GPU adapter for rendering ({detail}). Frames need any wgpu adapter: a GPU driver, \
         or a software one (Debian/Ubuntu: `apt-get install -y mesa-vulkan-drivers` for Vulkan \
         lavapipe; Mesa's GL llvmpipe also serves). `WGPU_BACKEND=vulkan` or `gl` picks one. \
         The simulation itself does not need an adapter: set `output.frame_every = 0` to run \
         without frames"
    )
}

/// Opens the first adapter wgpu offers (`WGPU_BACKEND` honoured), with its own limits and
/// `features`; `label` names the device in driver messages.
pub fn open(label: &str, features: wgpu::Features) -> Result<Device, String> {
    open_with(label, features, wgpu::Features::empty())
}

/// As [`open`], with also those of `optional` that the adapter has (see `Device::features`).
pub fn open_with(
    label: &str,
    features: wgpu::Features,
    optional: wgpu::Features,
) -> Result<Device, String> {
    open_explaining(label, features, optional, no_adapter_help)
}

/// Why the GPU solver found no device, with how to fix it.
pub fn no_solver_adapter_help(detail: &str) -> String {
    format!(
        "no GPU adapter for the GPU solver ({detail}). `--backend gpu` needs a wgpu adapter: a \
         GPU driver, or a software one (Debian/Ubuntu: `apt-get install -y mesa-vulkan-drivers` \
         for Vulkan lavapipe); `WGPU_BACKEND=vulkan` picks one. `--backend cpu` (or `auto`) runs \
         the scene without an adapter"
    )
}

/// As [`open_with`], explaining a missing adapter with `help`.
pub fn open_explaining(
    label: &str,
    features: wgpu::Features,
    optional: wgpu::Features,
    help: fn(&str) -> String,
) -> Result<Device, String> {
    // Vulkan (or Metal/DX12) first; GL only where none serves, since probing EGL prints display
    // warnings on headless machines. `WGPU_BACKEND` overrides both.
    let tries = match wgpu::Backends::from_env() {
        Some(b) => vec![b],
        None => vec![wgpu::Backends::PRIMARY, wgpu::Backends::GL],
    };
    let mut last = String::from("no backend enabled");
    let mut found = None;
    for backends in tries {
        let mut desc = wgpu::InstanceDescriptor::new_without_display_handle();
        desc.backends = backends;
        let instance = wgpu::Instance::new(desc);
        match pollster::block_on(instance.request_adapter(&wgpu::RequestAdapterOptions {
            power_preference: wgpu::PowerPreference::HighPerformance,
            force_fallback_adapter: false,
            compatible_surface: None,
            apply_limit_buckets: false,
        })) {
            Ok(a) => {
                found = Some(a);
                break;
            }
            Err(e) => last = format!("{backends:?}: {e}"),
        }
    }
    let adapter = found.ok_or_else(|| help(&last))?;
    let info = adapter.get_info();
    let limits = adapter.limits();
    let features = features | (optional & adapter.features());
    let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
        label: Some(label),
        required_features: features,
        required_limits: limits.clone(),
        experimental_features: wgpu::ExperimentalFeatures::disabled(),
        memory_hints: wgpu::MemoryHints::Performance,
        trace: wgpu::Trace::Off,
    }))
    .map_err(|e| help(&format!("{} refused a device: {e}", info.name)))?;
    Ok(Device {
        device,
        queue,
        limits,
        info,
        features,
    })
}

/// A bind-group layout of buffers at bindings 0, 1, … of the given types, visible to compute, and
/// the pipeline layout of that one group.
pub fn compute_layout(
    device: &wgpu::Device,
    label: &str,
    types: &[wgpu::BufferBindingType],
) -> (wgpu::BindGroupLayout, wgpu::PipelineLayout) {
    let entries: Vec<wgpu::BindGroupLayoutEntry> = types
        .iter()
        .enumerate()
        .map(|(k, &ty)| wgpu::BindGroupLayoutEntry {
            binding: k as u32,
            visibility: wgpu::ShaderStages::COMPUTE,
            ty: wgpu::BindingType::Buffer {
                ty,
                has_dynamic_offset: false,
                min_binding_size: None,
            },
            count: None,
        })
        .collect();
    let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
        label: Some(label),
        entries: &entries,
    });
    let pipeline = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
        label: Some(label),
        bind_group_layouts: &[Some(&layout)],
        immediate_size: 0,
    });
    (layout, pipeline)
}

/// The compute pipeline of `entry` in `module` over `layout`.
pub fn compute_pipeline(
    device: &wgpu::Device,
    layout: &wgpu::PipelineLayout,
    module: &wgpu::ShaderModule,
    entry: &str,
) -> wgpu::ComputePipeline {
    device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
        label: Some(entry),
        layout: Some(layout),
        module,
        entry_point: Some(entry),
        compilation_options: Default::default(),
        cache: None,
    })
}

/// What a frame colours its particles by, when the solver's device buffers provide the values
/// (`DeviceFrames`); the host path computes the same from a snapshot (`render::frame`).
#[derive(Clone, Debug, PartialEq)]
pub enum SplatValue {
    /// 0 normal, 1 superfluid, 2 wall.
    Species,
    /// |v| (cm/s); walls get the wall sentinel.
    Speed,
    /// The spin ω0 (rad/s) of normal particles, 0 on superfluid ones; walls the sentinel.
    Spin(f64),
    /// Pressure; walls the sentinel.
    Pressure,
    /// 2 ω0 m/ρ on normal particles, 0 elsewhere (the circulation-density frame).
    Circulation(f64),
    /// A colour slot per particle id for normal particles (superfluid 0, walls 1).
    Slots(Vec<u32>),
}

/// The splat inputs of one frame: where the view lies and what the particles are coloured by.
#[derive(Clone, Debug)]
pub struct SplatRequest {
    /// The view's top-left corner (cm) and scale.
    pub origin: (f64, f64),
    pub cm_per_pixel: f64,
    /// Disc radius over √(V/π).
    pub radius_factor: f64,
    pub value: SplatValue,
    /// The value walls carry in continuous fields (drawn in the wall grey).
    pub wall_sentinel: f32,
}

/// Splat inputs written on the device: one 16-byte record (x, y, r in pixels, value) per
/// particle, at the particle's id, and what the frame needs to know of them.
pub struct DeviceSplat {
    pub buffer: wgpu::Buffer,
    pub n: u32,
    /// The largest disc radius (px).
    pub rmax: f32,
    /// The smallest and largest value over fluid particles.
    pub lo: f64,
    pub hi: f64,
}

/// A solver whose particle state lives on a device: it writes a frame's splat inputs there, so
/// that frames are drawn without reading the state back (the GPU backend).
pub trait DeviceFrames {
    fn splat(&self, request: &SplatRequest) -> Result<DeviceSplat, String>;
}
