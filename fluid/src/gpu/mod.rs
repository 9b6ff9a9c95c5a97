//! The GPU backend (cargo feature `gpu`; docs/method.md, "The GPU backend"): the bulk
//! stream–collide kernel of [`crate::kernel::aa`] as a WGSL compute shader on wgpu, for a
//! single periodic level. The CPU path stays the reference: every GPU result is checked
//! against it (`fluid/tests/validation/gpu.rs`).
//!
//! - [`Gpu`]: the device, opened with the adapter's own limits (wgpu's defaults cap a storage
//!   binding at 128 MiB), and a copy kernel that measures the bandwidth the device reaches;
//! - [`GpuLevel`]: a periodic level resident on the device: populations as 19 storage
//!   buffers (structure of arrays, one per direction), the AA pattern's two parities as two
//!   pipelines of one shader, many steps per submission; and, as a
//!   [`crate::device::LevelDevice`], gather and scatter kernels that move the nodes the moving
//!   surface's boundary touches to the host and back (`SurfaceSolver::run_on`).
//!
//! Storage: f32, and f16s ([`GpuStored`]) where the device has `SHADER_F16`. Not on the GPU
//! yet (the spec refuses them): two levels, f16c.

pub mod bench;
mod level;
mod shader;
mod storage;

pub use level::GpuLevel;
pub use storage::GpuStored;

use std::time::Instant;

/// Why the GPU backend could not start or go on.
#[derive(Debug, thiserror::Error)]
pub enum GpuError {
    /// No adapter (no GPU, and no CPU Vulkan driver such as lavapipe either).
    #[error(
        "no GPU adapter found (on Debian, `apt-get install mesa-vulkan-drivers libvulkan1` \
         gives the CPU driver lavapipe): {0}"
    )]
    NoAdapter(String),
    /// The adapter refused the device.
    #[error("the GPU adapter {adapter} refused a device: {reason}")]
    Device {
        /// Adapter name.
        adapter: String,
        /// Its error.
        reason: String,
    },
    /// The grid does not fit the device's limits.
    #[error("{what} needs {needed} but the GPU adapter {adapter} allows {limit}")]
    Limit {
        /// What was asked for.
        what: String,
        /// How much was needed.
        needed: u64,
        /// The adapter's limit.
        limit: u64,
        /// Adapter name.
        adapter: String,
    },
    /// The device lacks a feature the case needs.
    #[error("the GPU adapter {adapter} cannot {what}")]
    Unsupported {
        /// Adapter name.
        adapter: String,
        /// What it cannot do.
        what: String,
    },
    /// Reading results back failed.
    #[error("reading GPU results back failed: {0}")]
    Readback(String),
}

impl From<GpuError> for crate::FluidError {
    fn from(e: GpuError) -> Self {
        crate::FluidError::Device(e.to_string())
    }
}

/// An open GPU device and its queue.
#[derive(Debug)]
pub struct Gpu {
    device: wgpu::Device,
    queue: wgpu::Queue,
    info: wgpu::AdapterInfo,
    limits: wgpu::Limits,
    features: wgpu::Features,
}

/// Threads per workgroup of every kernel here (one node or one vec4 per thread).
const WORKGROUP: u32 = 128;

impl Gpu {
    /// Opens the first high-performance adapter (a CPU driver if nothing else is there),
    /// requesting its own limits rather than wgpu's portable defaults.
    pub fn new() -> Result<Gpu, GpuError> {
        let instance =
            wgpu::Instance::new(wgpu::InstanceDescriptor::new_without_display_handle_from_env());
        let adapter = pollster::block_on(instance.request_adapter(&wgpu::RequestAdapterOptions {
            power_preference: wgpu::PowerPreference::HighPerformance,
            ..Default::default()
        }))
        .map_err(|e| GpuError::NoAdapter(e.to_string()))?;
        let info = adapter.get_info();
        let limits = adapter.limits();
        // 16-bit storage and arithmetic where the adapter has them (f16s populations).
        let features = adapter.features() & wgpu::Features::SHADER_F16;
        let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
            label: Some("flexswim fluid"),
            required_limits: limits.clone(),
            required_features: features,
            ..Default::default()
        }))
        .map_err(|e| GpuError::Device {
            adapter: info.name.clone(),
            reason: e.to_string(),
        })?;
        Ok(Gpu {
            device,
            queue,
            info,
            limits,
            features,
        })
    }

    /// The adapter's name and driver, e.g. `NVIDIA H100 (Vulkan, NVIDIA 550.54)`.
    pub fn name(&self) -> String {
        format!(
            "{} ({:?}, {} {})",
            self.info.name, self.info.backend, self.info.driver, self.info.driver_info
        )
    }

    /// Whether populations can be stored in 16 bits (f16s) on this device.
    pub fn has_f16(&self) -> bool {
        self.features.contains(wgpu::Features::SHADER_F16)
    }

    /// Whether the adapter is a CPU implementation (lavapipe, WARP, SwiftShader).
    pub fn is_cpu(&self) -> bool {
        self.info.device_type == wgpu::DeviceType::Cpu
    }

    /// An error unless one storage binding of `bytes` and `count` bindings fit the limits.
    fn check_bindings(&self, what: &str, bytes: u64, count: u32) -> Result<(), GpuError> {
        let limit = |needed: u64, limit: u64, what: String| {
            if needed > limit {
                Err(GpuError::Limit {
                    what,
                    needed,
                    limit,
                    adapter: self.info.name.clone(),
                })
            } else {
                Ok(())
            }
        };
        limit(
            bytes,
            self.limits
                .max_storage_buffer_binding_size
                .min(self.limits.max_buffer_size),
            format!("{what}: one storage buffer of bytes"),
        )?;
        limit(
            u64::from(count),
            u64::from(self.limits.max_storage_buffers_per_shader_stage),
            format!("{what}: storage buffers per shader"),
        )
    }

    /// A storage buffer of `bytes`, zeroed.
    fn storage(&self, label: &str, bytes: u64) -> wgpu::Buffer {
        self.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some(label),
            size: bytes,
            usage: wgpu::BufferUsages::STORAGE
                | wgpu::BufferUsages::COPY_DST
                | wgpu::BufferUsages::COPY_SRC,
            mapped_at_creation: false,
        })
    }

    /// Workgroup counts (x, y) that cover `threads` threads with no dimension above the
    /// adapter's limit; the shaders rebuild the thread index from `num_workgroups`.
    fn groups(&self, threads: u64) -> (u32, u32) {
        let groups = threads.div_ceil(u64::from(WORKGROUP));
        let max = u64::from(self.limits.max_compute_workgroups_per_dimension);
        let x = groups.min(max);
        (x as u32, groups.div_ceil(x.max(1)) as u32)
    }

    /// Waits until the queue is idle.
    fn wait(&self) -> Result<(), GpuError> {
        self.device
            .poll(wgpu::PollType::wait_indefinitely())
            .map(|_| ())
            .map_err(|e| GpuError::Readback(e.to_string()))
    }

    /// Copies `buffers` back to the host, in order.
    fn read_bytes(&self, buffers: &[&wgpu::Buffer]) -> Result<Vec<Vec<u8>>, GpuError> {
        let mut out = Vec::with_capacity(buffers.len());
        for b in buffers {
            let staging = self.device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("readback"),
                size: b.size(),
                usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            });
            let mut enc = self.device.create_command_encoder(&Default::default());
            enc.copy_buffer_to_buffer(b, 0, &staging, 0, b.size());
            self.queue.submit([enc.finish()]);
            out.push(self.map_read(&staging, b.size())?);
        }
        Ok(out)
    }

    /// The first `bytes` of a host-readable buffer once the queue is done with it (the
    /// buffer is unmapped again).
    fn map_read(&self, staging: &wgpu::Buffer, bytes: u64) -> Result<Vec<u8>, GpuError> {
        self.map_read_with(staging, bytes, |b| b.to_vec())
    }

    /// `read` of the first `bytes` of a host-readable buffer (mapped, so aligned for any
    /// element type) once the queue is done with it; the buffer is unmapped again.
    fn map_read_with<R>(
        &self,
        staging: &wgpu::Buffer,
        bytes: u64,
        read: impl FnOnce(&[u8]) -> R,
    ) -> Result<R, GpuError> {
        let (tx, rx) = std::sync::mpsc::channel();
        let slice = staging.slice(..bytes);
        slice.map_async(wgpu::MapMode::Read, move |r| drop(tx.send(r)));
        self.wait()?;
        rx.recv()
            .map_err(|e| GpuError::Readback(e.to_string()))?
            .map_err(|e| GpuError::Readback(e.to_string()))?;
        let view = slice
            .get_mapped_range()
            .map_err(|e| GpuError::Readback(e.to_string()))?;
        let out = read(&view);
        drop(view);
        staging.unmap();
        Ok(out)
    }

    /// A shader module from WGSL `source`; a shader the device rejects is an error naming
    /// `what`, not a panic.
    fn compile(&self, what: &str, source: String) -> Result<wgpu::ShaderModule, GpuError> {
        let scope = self.device.push_error_scope(wgpu::ErrorFilter::Validation);
        let module = self
            .device
            .create_shader_module(wgpu::ShaderModuleDescriptor {
                label: Some(what),
                source: wgpu::ShaderSource::Wgsl(source.into()),
            });
        if let Some(e) = pollster::block_on(scope.pop()) {
            let info = pollster::block_on(module.get_compilation_info());
            let why: Vec<String> = info.messages.iter().map(|m| m.message.clone()).collect();
            return Err(GpuError::Unsupported {
                adapter: self.info.name.clone(),
                what: format!(
                    "compile {what}: {}",
                    if why.is_empty() {
                        e.to_string()
                    } else {
                        why.join("; ")
                    }
                ),
            });
        }
        Ok(module)
    }

    /// The device's copy bandwidth, B/s: a kernel copying `bytes` between two buffers,
    /// `reps` times in one submission after one warm-up, bytes read plus written over the
    /// wall time (the roofline the bulk kernel is held to).
    pub fn copy_bandwidth(&self, bytes: u64, reps: u32) -> Result<f64, GpuError> {
        let bytes = bytes / 16 * 16;
        self.check_bindings("copy probe", bytes, 2)?;
        let src = self.storage("copy source", bytes);
        let dst = self.storage("copy destination", bytes);
        let module = self
            .device
            .create_shader_module(wgpu::ShaderModuleDescriptor {
                label: Some("copy"),
                source: wgpu::ShaderSource::Wgsl(shader::COPY.into()),
            });
        let pipeline = self
            .device
            .create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
                label: Some("copy"),
                layout: None,
                module: &module,
                entry_point: Some("main"),
                compilation_options: Default::default(),
                cache: None,
            });
        let bind = self.device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("copy"),
            layout: &pipeline.get_bind_group_layout(0),
            entries: &[
                wgpu::BindGroupEntry {
                    binding: 0,
                    resource: src.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 1,
                    resource: dst.as_entire_binding(),
                },
            ],
        });
        let (gx, gy) = self.groups(bytes / 16);
        let run = |n: u32| -> Result<f64, GpuError> {
            let mut enc = self.device.create_command_encoder(&Default::default());
            {
                let mut pass = enc.begin_compute_pass(&Default::default());
                pass.set_pipeline(&pipeline);
                pass.set_bind_group(0, &bind, &[]);
                for _ in 0..n {
                    pass.dispatch_workgroups(gx, gy, 1);
                }
            }
            let t = Instant::now();
            self.queue.submit([enc.finish()]);
            self.wait()?;
            Ok(t.elapsed().as_secs_f64())
        };
        run(1)?;
        let seconds = run(reps.max(1))?;
        Ok(2.0 * bytes as f64 * f64::from(reps.max(1)) / seconds)
    }
}
