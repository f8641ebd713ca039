//! Device creation, split from the work so that tests and callers can make
//! (or inject) the device once and run many simulations on it.

use super::GpuError;
use std::sync::{Arc, Mutex};
use std::time::Duration;

/// Environment variable that lets `auto` and `gpu` take a software adapter
/// (lavapipe, llvmpipe) when no hardware one exists: `GLOSSA_ALLOW_SOFTWARE_GPU=1`.
pub const ALLOW_SOFTWARE_ENV: &str = "GLOSSA_ALLOW_SOFTWARE_GPU";

/// How a GPU is looked for.
#[derive(Clone, Debug)]
pub struct GpuOptions {
    /// Accept a software adapter (wgpu `DeviceType::Cpu`: lavapipe,
    /// llvmpipe) when no hardware adapter exists. Tests set it; otherwise
    /// it is taken from [`ALLOW_SOFTWARE_ENV`].
    pub allow_software: bool,
    /// How long one wait for the device may take before it is reported as
    /// [`GpuError::Timeout`] (a hung or lost device, never a hang).
    pub timeout: Duration,
}

impl Default for GpuOptions {
    fn default() -> Self {
        GpuOptions {
            allow_software: software_allowed_by_env(),
            timeout: Duration::from_secs(120),
        }
    }
}

/// Whether [`ALLOW_SOFTWARE_ENV`] is set to 1 / true / yes.
pub fn software_allowed_by_env() -> bool {
    std::env::var(ALLOW_SOFTWARE_ENV)
        .map(|v| matches!(v.trim().to_ascii_lowercase().as_str(), "1" | "true" | "yes"))
        .unwrap_or(false)
}

/// A wgpu device with its queue, adapter description and error flags.
/// Cheap to clone (the handles are shared).
#[derive(Clone)]
pub struct GpuContext {
    pub device: wgpu::Device,
    pub queue: wgpu::Queue,
    pub info: wgpu::AdapterInfo,
    pub limits: wgpu::Limits,
    pub timeout: Duration,
    /// Set by the device-lost callback and the uncaptured-error handler.
    fault: Arc<Mutex<Option<String>>>,
    /// Every pass's pipeline, compiled by the first simulation on this
    /// device and shared by the later ones (a tracking makes a batch per
    /// window; compiling them again each time cost 0.3 s on lavapipe).
    pipelines: Arc<Mutex<Option<Arc<super::buffers::Pipelines>>>>,
}

impl std::fmt::Debug for GpuContext {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("GpuContext")
            .field("adapter", &self.info.name)
            .field("backend", &self.info.backend)
            .field("device_type", &self.info.device_type)
            .finish()
    }
}

/// Whether an adapter is a hardware GPU.
pub fn is_hardware(info: &wgpu::AdapterInfo) -> bool {
    matches!(
        info.device_type,
        wgpu::DeviceType::DiscreteGpu | wgpu::DeviceType::IntegratedGpu
    )
}

/// The first Mesa release whose lavapipe is known to compile glossa's passes
/// soundly (25.0.7 checked under valgrind; 22.3.6, Debian 12's own, writes
/// memory it has freed while compiling them: docs/gpu-lavapipe.md).
pub const LAVAPIPE_SOUND_FROM_MESA: u32 = 25;

/// A warning for a driver that may corrupt memory while
/// compiling glossa's passes: Mesa's software Vulkan driver (lavapipe)
/// before [`LAVAPIPE_SOUND_FROM_MESA`]. `None` for every other driver.
pub fn driver_warning(info: &wgpu::AdapterInfo) -> Option<String> {
    if info.backend != wgpu::Backend::Vulkan || info.driver != "llvmpipe" {
        return None;
    }
    let version = info.driver_info.strip_prefix("Mesa ")?;
    let major: u32 = version.split(['.', ' ', '-']).next()?.parse().ok()?;
    (major < LAVAPIPE_SOUND_FROM_MESA).then(|| {
        format!(
            "lavapipe from Mesa {} is older than {LAVAPIPE_SOUND_FROM_MESA}: Mesa 22.3's \
             corrupts the heap while compiling glossa's passes (crashes at random); \
             install Mesa {LAVAPIPE_SOUND_FROM_MESA} or newer (docs/gpu-lavapipe.md)",
            version.split(' ').next().unwrap_or(version)
        )
    })
}

fn rank(info: &wgpu::AdapterInfo) -> u32 {
    let ty = match info.device_type {
        wgpu::DeviceType::DiscreteGpu => 0,
        wgpu::DeviceType::IntegratedGpu => 1,
        wgpu::DeviceType::VirtualGpu => 2,
        wgpu::DeviceType::Other => 3,
        wgpu::DeviceType::Cpu => 4,
    };
    // Vulkan before GL for the same device type (lavapipe before llvmpipe).
    let backend = match info.backend {
        wgpu::Backend::Vulkan | wgpu::Backend::Metal | wgpu::Backend::Dx12 => 0,
        _ => 1,
    };
    ty * 2 + backend
}

impl GpuContext {
    /// Finds the best adapter and opens a device on it with the adapter's
    /// own limits. Hardware adapters (discrete, then integrated) come first;
    /// a software adapter is taken only with `allow_software`.
    pub fn new(options: &GpuOptions) -> Result<GpuContext, GpuError> {
        let instance =
            wgpu::Instance::new(wgpu::InstanceDescriptor::new_without_display_handle_from_env());
        let mut adapters = pollster::block_on(instance.enumerate_adapters(wgpu::Backends::all()));
        adapters.sort_by_key(|a| rank(&a.get_info()));
        let found: Vec<String> = adapters
            .iter()
            .map(|a| {
                let i = a.get_info();
                format!("{} ({:?}, {:?})", i.name, i.device_type, i.backend)
            })
            .collect();
        let chosen = adapters.into_iter().find(|a| {
            let i = a.get_info();
            is_hardware(&i)
                || (options.allow_software && i.device_type == wgpu::DeviceType::Cpu)
                || matches!(
                    i.device_type,
                    wgpu::DeviceType::VirtualGpu | wgpu::DeviceType::Other
                ) && options.allow_software
        });
        let adapter = match chosen {
            Some(a) => a,
            None if found.is_empty() => return Err(GpuError::NoAdapter),
            None => return Err(GpuError::SoftwareOnly { found }),
        };
        let info = adapter.get_info();
        let limits = adapter.limits();
        let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
            label: Some("glossa"),
            required_features: wgpu::Features::empty(),
            required_limits: limits.clone(),
            experimental_features: wgpu::ExperimentalFeatures::disabled(),
            memory_hints: wgpu::MemoryHints::Performance,
            trace: wgpu::Trace::Off,
        }))
        .map_err(|e| GpuError::RequestDevice(e.to_string()))?;
        let fault = Arc::new(Mutex::new(None));
        {
            let fault = fault.clone();
            device.set_device_lost_callback(move |reason, message| {
                let mut f = fault.lock().unwrap_or_else(|p| p.into_inner());
                f.get_or_insert_with(|| format!("device lost ({reason:?}): {message}"));
            });
        }
        {
            let fault = fault.clone();
            device.on_uncaptured_error(Arc::new(move |error: wgpu::Error| {
                let mut f = fault.lock().unwrap_or_else(|p| p.into_inner());
                f.get_or_insert_with(|| format!("wgpu error: {error}"));
            }));
        }
        Ok(GpuContext {
            device,
            queue,
            info,
            limits,
            timeout: options.timeout,
            fault,
            pipelines: Arc::new(Mutex::new(None)),
        })
    }

    /// The passes' pipelines on this device, compiled on first use.
    pub(crate) fn pipelines(&self) -> Result<Arc<super::buffers::Pipelines>, GpuError> {
        let mut cached = self.pipelines.lock().unwrap_or_else(|p| p.into_inner());
        if let Some(p) = cached.as_ref() {
            return Ok(p.clone());
        }
        let p = Arc::new(super::buffers::Pipelines::new(self)?);
        *cached = Some(p.clone());
        Ok(p)
    }

    /// Compiles every compute pass on this device now (otherwise the first
    /// simulation does) and returns how long it took: a check of the
    /// driver, which is what `glossa gpu` runs.
    pub fn compile_passes(&self) -> Result<Duration, GpuError> {
        let start = std::time::Instant::now();
        self.pipelines()?;
        self.check()?;
        Ok(start.elapsed())
    }

    /// The adapter's name, e.g. `llvmpipe (LLVM 15.0.6, 256 bits)`.
    pub fn adapter_name(&self) -> &str {
        &self.info.name
    }

    /// A one-line description: name, type and backend, and the
    /// [`driver_warning`] if the driver has one.
    pub fn describe(&self) -> String {
        let warning = driver_warning(&self.info)
            .map(|w| format!("; warning: {w}"))
            .unwrap_or_default();
        format!(
            "{} ({:?}, {:?}){warning}",
            self.info.name, self.info.device_type, self.info.backend
        )
    }

    /// Whether the device is a software rasteriser (lavapipe, llvmpipe).
    pub fn is_software(&self) -> bool {
        !is_hardware(&self.info)
    }

    /// The first device loss or uncaptured error, if any.
    pub fn check(&self) -> Result<(), GpuError> {
        let f = self.fault.lock().unwrap_or_else(|p| p.into_inner());
        match f.as_ref() {
            Some(m) if m.starts_with("device lost") => Err(GpuError::DeviceLost(m.clone())),
            Some(m) => Err(GpuError::Wgpu(m.clone())),
            None => Ok(()),
        }
    }

    /// Waits for `submission` to finish, at most [`GpuContext::timeout`].
    pub fn wait(&self, submission: wgpu::SubmissionIndex) -> Result<(), GpuError> {
        self.device
            .poll(wgpu::PollType::Wait {
                submission_index: Some(submission),
                timeout: Some(self.timeout),
            })
            .map_err(|e| match e {
                wgpu::PollError::Timeout => GpuError::Timeout(self.timeout),
                other => GpuError::DeviceLost(other.to_string()),
            })?;
        self.check()
    }

    /// Maps `buffer` (MAP_READ) after `submission`, hands its bytes to
    /// `read`, and unmaps it.
    pub fn read_buffer<T>(
        &self,
        buffer: &wgpu::Buffer,
        submission: wgpu::SubmissionIndex,
        read: impl FnOnce(&[u8]) -> T,
    ) -> Result<T, GpuError> {
        let (tx, rx) = std::sync::mpsc::channel();
        buffer.map_async(wgpu::MapMode::Read, .., move |r| {
            let _ = tx.send(r);
        });
        self.wait(submission)?;
        match rx.recv_timeout(self.timeout) {
            Ok(Ok(())) => {}
            Ok(Err(e)) => return Err(GpuError::Map(e.to_string())),
            Err(_) => return Err(GpuError::Timeout(self.timeout)),
        }
        let out = {
            let view = buffer
                .get_mapped_range(..)
                .map_err(|e| GpuError::Map(e.to_string()))?;
            read(&view)
        };
        buffer.unmap();
        Ok(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn lavapipe(driver_info: &str) -> wgpu::AdapterInfo {
        wgpu::AdapterInfo {
            name: "llvmpipe (LLVM 15.0.6, 256 bits)".into(),
            vendor: 65541,
            device: 0,
            device_type: wgpu::DeviceType::Cpu,
            device_pci_bus_id: String::new(),
            driver: "llvmpipe".into(),
            driver_info: driver_info.into(),
            backend: wgpu::Backend::Vulkan,
            subgroup_min_size: 8,
            subgroup_max_size: 8,
            transient_saves_memory: Some(false),
            limit_bucket: None,
        }
    }

    #[test]
    fn debian_12s_lavapipe_is_warned_of_and_a_newer_one_is_not() {
        let old = driver_warning(&lavapipe("Mesa 22.3.6 (LLVM 15.0.6)")).expect("a warning");
        assert!(old.contains("Mesa 22.3.6 is older than 25"), "{old}");
        assert!(old.contains("docs/gpu-lavapipe.md"), "{old}");
        assert_eq!(
            driver_warning(&lavapipe("Mesa 25.0.7-2~bpo12+1 (LLVM 15.0.6)")),
            None
        );
        assert_eq!(driver_warning(&lavapipe("Mesa 26.1.0")), None);
        // Not Mesa's lavapipe, or a version that cannot be read: no claim.
        let mut gl = lavapipe("Mesa 22.3.6");
        gl.backend = wgpu::Backend::Gl;
        assert_eq!(driver_warning(&gl), None);
        let mut nvidia = lavapipe("560.35.03");
        nvidia.driver = "NVIDIA".into();
        nvidia.device_type = wgpu::DeviceType::DiscreteGpu;
        assert_eq!(driver_warning(&nvidia), None);
        assert_eq!(driver_warning(&lavapipe("unknown")), None);
    }
}
