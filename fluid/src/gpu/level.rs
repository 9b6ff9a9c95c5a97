//! [`GpuLevel`]: one periodic level on the device, loaded from and read back into a CPU
//! [`Level`], so the CPU's initialisation, moments and checks serve both backends.

use super::{shader, Gpu, GpuError, GpuStored};
use crate::collision::Relaxation;
use crate::lattice::{opposite, C, Q};
use crate::level::Level;
use std::time::Instant;

/// The uniform block of `collide.wgsl` (`Params`), laid out as WGSL lays it out.
#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct Params {
    dims: [u32; 3],
    n: u32,
    shear: f32,
    bulk: f32,
    force: [f32; 3],
    pad: [u32; 3],
}

/// A periodic level of deviations on the GPU, stored as `T` (f32 or f16s), computed in f32,
/// stepped with the AA pattern.
#[derive(Debug)]
pub struct GpuLevel<'g, T: GpuStored = f32> {
    gpu: &'g Gpu,
    dims: [usize; 3],
    nu: f64,
    force: [f64; 3],
    steps: u64,
    /// One buffer per direction, node x fastest.
    arrays: Vec<wgpu::Buffer>,
    /// Even, odd.
    pipelines: [wgpu::ComputePipeline; 2],
    bind: wgpu::BindGroup,
    groups: (u32, u32),
    format: std::marker::PhantomData<T>,
}

impl<'g, T: GpuStored> GpuLevel<'g, T> {
    /// The device copy of `level`: its populations, viscosity, force and step count.
    pub fn from_level(gpu: &'g Gpu, level: &Level<T>) -> Result<GpuLevel<'g, T>, GpuError> {
        if T::NEEDS_F16 && !gpu.has_f16() {
            return Err(GpuError::Unsupported {
                adapter: gpu.info.name.clone(),
                what: format!("store {} populations (no SHADER_F16)", T::NAME),
            });
        }
        let dims = level.dims();
        let n = dims[0] * dims[1] * dims[2];
        let too_many = || GpuError::Limit {
            what: format!("grid {dims:?}: node count"),
            needed: n as u64,
            limit: u64::from(u32::MAX),
            adapter: gpu.info.name.clone(),
        };
        let n32 = u32::try_from(n).map_err(|_| too_many())?;
        // Buffer sizes are whole 4-byte words.
        let bytes = (T::BYTES * n).div_ceil(4) as u64 * 4;
        gpu.check_bindings(&format!("grid {dims:?}"), bytes, Q as u32)?;
        let arrays: Vec<wgpu::Buffer> = (0..Q)
            .map(|q| gpu.storage(&format!("f{q}"), bytes))
            .collect();
        let relax = Relaxation::<f32>::new(level.viscosity(), level.force());
        let params = Params {
            dims: dims.map(|d| d as u32),
            n: n32,
            shear: relax.shear,
            bulk: relax.bulk,
            force: relax.force,
            pad: [0; 3],
        };
        let uniform = gpu.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("params"),
            size: std::mem::size_of::<Params>() as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        gpu.queue
            .write_buffer(&uniform, 0, bytemuck::bytes_of(&params));
        // A shader the device rejects is an error to report, not a panic.
        let scope = gpu.device.push_error_scope(wgpu::ErrorFilter::Validation);
        let module = gpu
            .device
            .create_shader_module(wgpu::ShaderModuleDescriptor {
                label: Some("stream_collide"),
                source: wgpu::ShaderSource::Wgsl(shader::stream_collide::<T>().into()),
            });
        if let Some(e) = pollster::block_on(scope.pop()) {
            let info = pollster::block_on(module.get_compilation_info());
            let why: Vec<String> = info.messages.iter().map(|m| m.message.clone()).collect();
            return Err(GpuError::Unsupported {
                adapter: gpu.info.name.clone(),
                what: format!(
                    "compile the {} stream-collide shader: {}",
                    T::NAME,
                    if why.is_empty() {
                        e.to_string()
                    } else {
                        why.join("; ")
                    }
                ),
            });
        }
        // One explicit layout, so one bind group serves both parities' pipelines.
        let storage = |binding: u32| wgpu::BindGroupLayoutEntry {
            binding,
            visibility: wgpu::ShaderStages::COMPUTE,
            ty: wgpu::BindingType::Buffer {
                ty: wgpu::BufferBindingType::Storage { read_only: false },
                has_dynamic_offset: false,
                min_binding_size: None,
            },
            count: None,
        };
        let mut layout_entries: Vec<wgpu::BindGroupLayoutEntry> =
            (0..Q as u32).map(storage).collect();
        layout_entries.push(wgpu::BindGroupLayoutEntry {
            ty: wgpu::BindingType::Buffer {
                ty: wgpu::BufferBindingType::Uniform,
                has_dynamic_offset: false,
                min_binding_size: None,
            },
            ..storage(Q as u32)
        });
        let bind_layout = gpu
            .device
            .create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
                label: Some("level"),
                entries: &layout_entries,
            });
        let layout = gpu
            .device
            .create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
                label: Some("level"),
                bind_group_layouts: &[Some(&bind_layout)],
                immediate_size: 0,
            });
        let pipeline = |odd: bool| {
            gpu.device
                .create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
                    label: Some(if odd { "odd step" } else { "even step" }),
                    layout: Some(&layout),
                    module: &module,
                    entry_point: Some("main"),
                    compilation_options: wgpu::PipelineCompilationOptions {
                        constants: &[("ODD", if odd { 1.0 } else { 0.0 })],
                        ..Default::default()
                    },
                    cache: None,
                })
        };
        let pipelines = [pipeline(false), pipeline(true)];
        let mut entries: Vec<wgpu::BindGroupEntry> = arrays
            .iter()
            .enumerate()
            .map(|(q, b)| wgpu::BindGroupEntry {
                binding: q as u32,
                resource: b.as_entire_binding(),
            })
            .collect();
        entries.push(wgpu::BindGroupEntry {
            binding: Q as u32,
            resource: uniform.as_entire_binding(),
        });
        let bind = gpu.device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("level"),
            layout: &bind_layout,
            entries: &entries,
        });
        let mut out = GpuLevel {
            gpu,
            dims,
            nu: level.viscosity(),
            force: level.force(),
            steps: level.steps(),
            arrays,
            pipelines,
            bind,
            groups: gpu.groups(n as u64),
            format: std::marker::PhantomData,
        };
        out.upload(level);
        Ok(out)
    }

    /// Node counts.
    pub fn dims(&self) -> [usize; 3] {
        self.dims
    }

    /// Steps taken (counted from the CPU level it was loaded from).
    pub fn steps(&self) -> u64 {
        self.steps
    }

    /// Node index on the device, wrapped periodically.
    fn node(&self, x: [i64; 3]) -> usize {
        let [nx, ny, nz] = self.dims.map(|d| d as i64);
        (x[0].rem_euclid(nx) + nx * (x[1].rem_euclid(ny) + ny * x[2].rem_euclid(nz))) as usize
    }

    /// (array, node) where f_i(x) waits at the current step's parity, as
    /// [`Level::incoming_index`] says for the CPU.
    fn incoming(&self, i: usize, x: [i64; 3]) -> (usize, usize) {
        if self.steps.is_multiple_of(2) {
            (i, self.node(x))
        } else {
            let c = C[i];
            let from = [
                x[0] - i64::from(c[0]),
                x[1] - i64::from(c[1]),
                x[2] - i64::from(c[2]),
            ];
            (opposite(i), self.node(from))
        }
    }

    /// Every node's f_i from `level` into the device arrays.
    fn upload(&mut self, level: &Level<T>) {
        let n = self.dims.iter().product::<usize>();
        let mut host = vec![vec![T::default(); n]; Q];
        self.for_each_node(|x| {
            let g = level.node_populations(x);
            for (i, v) in g.iter().enumerate() {
                let (a, k) = self.incoming(i, x);
                // Exact: `v` is a stored value of this format.
                host[a][k] = T::from_f64(*v);
            }
        });
        for (b, h) in self.arrays.iter().zip(&host) {
            let mut bytes = Vec::with_capacity(b.size() as usize);
            for v in h {
                v.to_bytes(&mut bytes);
            }
            bytes.resize(b.size() as usize, 0);
            self.gpu.queue.write_buffer(b, 0, &bytes);
        }
    }

    fn for_each_node(&self, mut f: impl FnMut([i64; 3])) {
        let [nx, ny, nz] = self.dims.map(|d| d as i64);
        for z in 0..nz {
            for y in 0..ny {
                for x in 0..nx {
                    f([x, y, z]);
                }
            }
        }
    }

    /// `steps` stream–collide steps, all in one submission; returns once the device is done.
    pub fn stream_collide(&mut self, steps: u64) -> Result<(), GpuError> {
        let gpu = self.gpu;
        // Submissions of at most 256 steps, so a long run does not build one huge command list.
        let mut left = steps;
        while left > 0 {
            let batch = left.min(256);
            let mut enc = gpu.device.create_command_encoder(&Default::default());
            {
                let mut pass = enc.begin_compute_pass(&Default::default());
                pass.set_bind_group(0, &self.bind, &[]);
                for s in 0..batch {
                    let odd = (self.steps + s) % 2 == 1;
                    pass.set_pipeline(&self.pipelines[usize::from(odd)]);
                    pass.dispatch_workgroups(self.groups.0, self.groups.1, 1);
                }
            }
            gpu.queue.submit([enc.finish()]);
            self.steps += batch;
            left -= batch;
        }
        gpu.wait()
    }

    /// Wall seconds of `steps` steps (after the device finished whatever was queued).
    pub fn time_steps(&mut self, steps: u64) -> Result<f64, GpuError> {
        self.gpu.wait()?;
        let t = Instant::now();
        self.stream_collide(steps)?;
        Ok(t.elapsed().as_secs_f64())
    }

    /// The device state as a CPU level (same viscosity, force and step count), for output,
    /// moments and comparison with the CPU kernel.
    pub fn to_level(&self) -> Result<Level<T>, GpuError> {
        let refs: Vec<&wgpu::Buffer> = self.arrays.iter().collect();
        let host = self.gpu.read_bytes(&refs)?;
        let mut level = Level::<T>::new(self.dims, self.nu, self.force);
        let zeros = vec![0.0; level.populations().raw().len()];
        level.restore(&zeros, self.steps);
        self.for_each_node(|x| {
            let idx = level.incoming_indices(x);
            for (i, &at) in idx.iter().enumerate() {
                let (a, k) = self.incoming(i, x);
                level.set_value(at, T::from_bytes(&host[a], k).to_f64());
            }
        });
        Ok(level)
    }
}
