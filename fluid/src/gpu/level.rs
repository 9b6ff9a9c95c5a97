//! [`GpuLevel`]: one periodic level on the device, loaded from and read back into a CPU
//! [`Level`], so the CPU's initialisation, moments and checks serve both backends.

use super::{shader, Gpu, GpuError, GpuStored};
use crate::boundary::GatheredNodes;
use crate::collision::Relaxation;
use crate::device::LevelDevice;
use crate::error::FluidError;
use crate::lattice::{opposite, C, CS2, Q};
use crate::level::Level;
use crate::moments::{FieldStats, Unstable};
use crate::surface::node_of;
use std::sync::Arc;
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
pub struct GpuLevel<T: GpuStored = f32> {
    gpu: Arc<Gpu>,
    dims: [usize; 3],
    nu: f64,
    force: [f64; 3],
    steps: u64,
    /// One buffer per direction, node x fastest.
    arrays: Vec<wgpu::Buffer>,
    uniform: wgpu::Buffer,
    /// Even, odd.
    pipelines: [wgpu::ComputePipeline; 2],
    gather: wgpu::ComputePipeline,
    scatter: wgpu::ComputePipeline,
    /// The field sweep, even and odd.
    stats: [wgpu::ComputePipeline; 2],
    /// Its per-workgroup results.
    sweep: Sweep,
    layout: wgpu::BindGroupLayout,
    bind: wgpu::BindGroup,
    groups: (u32, u32),
    /// The boundary's round trip (gather, scatter): its buffers, grown as needed.
    transfer: Transfer,
    /// The host side of one transfer, (array, node) and value per population, reused so a
    /// warm step allocates nothing.
    host_slots: Vec<[u32; 2]>,
    host_vals: Vec<f32>,
    format: std::marker::PhantomData<T>,
}

/// Buffers of the gather and scatter kernels: (array, node) per value, the values, their
/// count, and the host-readable copy of gathered values.
#[derive(Debug)]
struct Transfer {
    capacity: u64,
    slots: wgpu::Buffer,
    vals: wgpu::Buffer,
    count: wgpu::Buffer,
    staging: wgpu::Buffer,
}

/// Per-workgroup results of the field sweep (Σ ρu and max u² as a vec4, the first unstable
/// node) and their host-readable copies.
#[derive(Debug)]
struct Sweep {
    groups: u64,
    partial: wgpu::Buffer,
    bad: wgpu::Buffer,
    partial_host: wgpu::Buffer,
    bad_host: wgpu::Buffer,
}

impl Sweep {
    fn new(gpu: &Gpu, groups: u64) -> Sweep {
        use wgpu::BufferUsages as U;
        let buffer = |label, size, usage| gpu_buffer(gpu, label, size, usage);
        Sweep {
            groups,
            partial: buffer("sweep sums", 16 * groups, U::STORAGE | U::COPY_SRC),
            bad: buffer("sweep first unstable", 4 * groups, U::STORAGE | U::COPY_SRC),
            partial_host: buffer("sweep sums, host", 16 * groups, U::MAP_READ | U::COPY_DST),
            bad_host: buffer(
                "sweep first unstable, host",
                4 * groups,
                U::MAP_READ | U::COPY_DST,
            ),
        }
    }
}

fn gpu_buffer(gpu: &Gpu, label: &str, size: u64, usage: wgpu::BufferUsages) -> wgpu::Buffer {
    gpu.device.create_buffer(&wgpu::BufferDescriptor {
        label: Some(label),
        size,
        usage,
        mapped_at_creation: false,
    })
}

impl Transfer {
    fn new(gpu: &Gpu, capacity: u64) -> Transfer {
        let buffer = |label, size, usage| gpu_buffer(gpu, label, size, usage);
        use wgpu::BufferUsages as U;
        Transfer {
            capacity,
            slots: buffer("slots", 8 * capacity, U::STORAGE | U::COPY_DST),
            vals: buffer(
                "values",
                4 * capacity,
                U::STORAGE | U::COPY_DST | U::COPY_SRC,
            ),
            count: buffer("count", 16, U::UNIFORM | U::COPY_DST),
            staging: buffer("gathered", 4 * capacity, U::MAP_READ | U::COPY_DST),
        }
    }
}

impl<T: GpuStored> GpuLevel<T> {
    /// The device copy of `level`: its populations, viscosity, force and step count.
    pub fn from_level(gpu: &Arc<Gpu>, level: &Level<T>) -> Result<GpuLevel<T>, GpuError> {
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
        // Storage bindings: the populations, the transfer's slots and values, the sweep's two.
        gpu.check_bindings(&format!("grid {dims:?}"), bytes, Q as u32 + 4)?;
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
        let module = gpu.compile(
            &format!("the {} stream-collide shader", T::NAME),
            shader::stream_collide::<T>(),
        )?;
        let boundary = gpu.compile(
            &format!("the {} gather-scatter shader", T::NAME),
            shader::gather_scatter::<T>(),
        )?;
        let sweep_module = gpu.compile(
            &format!("the {} field-sweep shader", T::NAME),
            shader::field_stats::<T>(crate::safety::MACH_LIMIT.powi(2) * CS2),
        )?;
        // One explicit layout, so one bind group serves every pipeline: the populations, the
        // kernel's parameters, then the gather-scatter buffers.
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
        let uniform_at = |binding: u32| wgpu::BindGroupLayoutEntry {
            ty: wgpu::BindingType::Buffer {
                ty: wgpu::BufferBindingType::Uniform,
                has_dynamic_offset: false,
                min_binding_size: None,
            },
            ..storage(binding)
        };
        let q = Q as u32;
        let mut layout_entries: Vec<wgpu::BindGroupLayoutEntry> = (0..q).map(storage).collect();
        layout_entries.push(uniform_at(q));
        layout_entries.push(wgpu::BindGroupLayoutEntry {
            ty: wgpu::BindingType::Buffer {
                ty: wgpu::BufferBindingType::Storage { read_only: true },
                has_dynamic_offset: false,
                min_binding_size: None,
            },
            ..storage(q + 1)
        });
        layout_entries.push(storage(q + 2));
        layout_entries.push(uniform_at(q + 3));
        layout_entries.push(storage(q + 4));
        layout_entries.push(storage(q + 5));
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
        let pipeline_of = |module: &wgpu::ShaderModule, odd: bool| {
            gpu.device
                .create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
                    label: Some(if odd { "odd step" } else { "even step" }),
                    layout: Some(&layout),
                    module,
                    entry_point: Some("main"),
                    compilation_options: wgpu::PipelineCompilationOptions {
                        constants: &[("ODD", if odd { 1.0 } else { 0.0 })],
                        ..Default::default()
                    },
                    cache: None,
                })
        };
        let pipelines = [pipeline_of(&module, false), pipeline_of(&module, true)];
        let stats = [
            pipeline_of(&sweep_module, false),
            pipeline_of(&sweep_module, true),
        ];
        let kernel = |entry: &str| {
            gpu.device
                .create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
                    label: Some(entry),
                    layout: Some(&layout),
                    module: &boundary,
                    entry_point: Some(entry),
                    compilation_options: Default::default(),
                    cache: None,
                })
        };
        let (gather, scatter) = (kernel("gather"), kernel("scatter"));
        let transfer = Transfer::new(gpu, 4096);
        let groups = gpu.groups(n as u64);
        let sweep = Sweep::new(gpu, u64::from(groups.0) * u64::from(groups.1));
        let bind = bind_group(gpu, &bind_layout, &arrays, &uniform, &transfer, &sweep);
        let mut out = GpuLevel {
            gpu: gpu.clone(),
            dims,
            nu: level.viscosity(),
            force: level.force(),
            steps: level.steps(),
            arrays,
            uniform,
            pipelines,
            gather,
            scatter,
            stats,
            sweep,
            layout: bind_layout,
            bind,
            groups,
            transfer,
            host_slots: Vec::new(),
            host_vals: Vec::new(),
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
        self.steps = level.steps();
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
        let gpu = &*self.gpu;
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
        let mut level = Level::<T>::new(self.dims, self.nu, self.force);
        self.read_into(&mut level)?;
        Ok(level)
    }

    /// The device state into `level` (same grid), step count included.
    fn read_into(&self, level: &mut Level<T>) -> Result<(), GpuError> {
        let refs: Vec<&wgpu::Buffer> = self.arrays.iter().collect();
        let host = self.gpu.read_bytes(&refs)?;
        let zeros = vec![0.0; level.populations().raw().len()];
        level.restore(&zeros, self.steps);
        self.for_each_node(|x| {
            let idx = level.incoming_indices(x);
            for (i, &at) in idx.iter().enumerate() {
                let (a, k) = self.incoming(i, x);
                level.set_value(at, T::from_bytes(&host[a], k).to_f64());
            }
        });
        Ok(())
    }

    /// The field sweep of [`Level::field_stats`] over every node, on the device: Σ ρu
    /// (per workgroup in f32, then over the groups in order in f64), the largest |u|, and the
    /// first node with NaN or Mach > [`crate::safety::MACH_LIMIT`], classified on the host
    /// from its populations.
    pub fn field_stats(&mut self) -> Result<FieldStats, GpuError> {
        let gpu = &*self.gpu;
        let sw = &self.sweep;
        let mut enc = gpu.device.create_command_encoder(&Default::default());
        {
            let mut pass = enc.begin_compute_pass(&Default::default());
            pass.set_bind_group(0, &self.bind, &[]);
            pass.set_pipeline(&self.stats[usize::from(self.steps % 2 == 1)]);
            pass.dispatch_workgroups(self.groups.0, self.groups.1, 1);
        }
        enc.copy_buffer_to_buffer(&sw.partial, 0, &sw.partial_host, 0, 16 * sw.groups);
        enc.copy_buffer_to_buffer(&sw.bad, 0, &sw.bad_host, 0, 4 * sw.groups);
        gpu.queue.submit([enc.finish()]);
        let (momentum, u2) = gpu.map_read_with(&sw.partial_host, 16 * sw.groups, |b| {
            let mut momentum = [0.0f64; 3];
            let mut u2 = 0.0f64;
            for v in bytemuck::cast_slice::<u8, [f32; 4]>(b) {
                for a in 0..3 {
                    momentum[a] += f64::from(v[a]);
                }
                u2 = u2.max(f64::from(v[3]));
            }
            (momentum, u2)
        })?;
        let first = gpu.map_read_with(&sw.bad_host, 4 * sw.groups, |b| {
            bytemuck::cast_slice::<u8, u32>(b).iter().copied().min()
        })?;
        let first = first.filter(|&k| k != u32::MAX);
        let first_unstable = match first {
            None => None,
            Some(k) => {
                let k = k as usize;
                let cell = self.coords(k).map(|c| c as usize);
                self.set_slots(&[k]);
                self.transfer(false)?;
                let g: [f64; Q] = std::array::from_fn(|i| f64::from(self.host_vals[i]));
                let (d, u) = crate::collision::moments(&g, self.force);
                let speed2 = u.iter().map(|c| c * c).sum::<f64>();
                Some((
                    cell,
                    if speed2.is_finite() && (1.0 + d).is_finite() {
                        Unstable::Mach((speed2 / CS2).sqrt())
                    } else {
                        Unstable::NotFinite
                    },
                ))
            }
        };
        Ok(FieldStats {
            momentum,
            max_speed: u2.sqrt(),
            first_unstable,
        })
    }

    /// The coordinates of device node `k` (x fastest).
    fn coords(&self, k: usize) -> [i64; 3] {
        node_of(self.dims, k)
    }

    /// The transfer's (array, device node) of f_i at each node of `nodes`, in the order of
    /// [`GatheredNodes::fill`].
    fn set_slots(&mut self, nodes: &[usize]) {
        let mut slots = std::mem::take(&mut self.host_slots);
        slots.clear();
        for &k in nodes {
            let x = self.coords(k);
            for i in 0..Q {
                let (a, n) = self.incoming(i, x);
                slots.push([a as u32, n as u32]);
            }
        }
        self.host_slots = slots;
    }

    /// Room for `count` values in the transfer buffers (the bind group follows them).
    fn reserve(&mut self, count: u64) {
        if count > self.transfer.capacity {
            self.transfer = Transfer::new(&self.gpu, count.next_power_of_two());
            self.bind = bind_group(
                &self.gpu,
                &self.layout,
                &self.arrays,
                &self.uniform,
                &self.transfer,
                &self.sweep,
            );
        }
    }

    /// Runs the gather kernel over the transfer's slots, its values into `host_vals`, or the
    /// scatter kernel writing `host_vals` there.
    fn transfer(&mut self, write: bool) -> Result<(), GpuError> {
        let count = self.host_slots.len() as u64;
        if count == 0 {
            self.host_vals.clear();
            return Ok(());
        }
        self.reserve(count);
        let gpu = &*self.gpu;
        let t = &self.transfer;
        gpu.queue
            .write_buffer(&t.slots, 0, bytemuck::cast_slice(&self.host_slots));
        gpu.queue
            .write_buffer(&t.count, 0, bytemuck::cast_slice(&[count as u32, 0, 0, 0]));
        if write {
            gpu.queue
                .write_buffer(&t.vals, 0, bytemuck::cast_slice(&self.host_vals));
        }
        let mut enc = gpu.device.create_command_encoder(&Default::default());
        {
            let mut pass = enc.begin_compute_pass(&Default::default());
            pass.set_bind_group(0, &self.bind, &[]);
            pass.set_pipeline(if write { &self.scatter } else { &self.gather });
            let (gx, gy) = gpu.groups(count);
            pass.dispatch_workgroups(gx, gy, 1);
        }
        if write {
            // Queued only: the next kernel or read is ordered after it.
            gpu.queue.submit([enc.finish()]);
            return Ok(());
        }
        enc.copy_buffer_to_buffer(&t.vals, 0, &t.staging, 0, 4 * count);
        gpu.queue.submit([enc.finish()]);
        let vals = &mut self.host_vals;
        gpu.map_read_with(&t.staging, 4 * count, |b| {
            vals.clear();
            vals.extend_from_slice(bytemuck::cast_slice(b));
        })
    }
}

/// The one bind group of a level's pipelines: populations, parameters, transfer buffers.
fn bind_group(
    gpu: &Gpu,
    layout: &wgpu::BindGroupLayout,
    arrays: &[wgpu::Buffer],
    uniform: &wgpu::Buffer,
    transfer: &Transfer,
    sweep: &Sweep,
) -> wgpu::BindGroup {
    let t = transfer;
    let entries: Vec<wgpu::BindGroupEntry> = arrays
        .iter()
        .chain([
            uniform,
            &t.slots,
            &t.vals,
            &t.count,
            &sweep.partial,
            &sweep.bad,
        ])
        .enumerate()
        .map(|(q, b)| wgpu::BindGroupEntry {
            binding: q as u32,
            resource: b.as_entire_binding(),
        })
        .collect();
    gpu.device.create_bind_group(&wgpu::BindGroupDescriptor {
        label: Some("level"),
        layout,
        entries: &entries,
    })
}

impl<T: GpuStored> LevelDevice<T> for GpuLevel<T> {
    fn name(&self) -> String {
        self.gpu.name()
    }
    fn steps(&self) -> u64 {
        self.steps
    }
    fn stream_collide(&mut self) -> Result<(), FluidError> {
        // Queued only: the gather that follows waits for it.
        let gpu = &*self.gpu;
        let mut enc = gpu.device.create_command_encoder(&Default::default());
        {
            let mut pass = enc.begin_compute_pass(&Default::default());
            pass.set_bind_group(0, &self.bind, &[]);
            pass.set_pipeline(&self.pipelines[usize::from(self.steps % 2 == 1)]);
            pass.dispatch_workgroups(self.groups.0, self.groups.1, 1);
        }
        gpu.queue.submit([enc.finish()]);
        self.steps += 1;
        Ok(())
    }
    fn gather(&mut self, nodes: &mut GatheredNodes<T>) -> Result<(), FluidError> {
        self.set_slots(nodes.nodes());
        self.transfer(false)?;
        nodes.fill(self.host_vals.iter().map(|&v| f64::from(v)));
        Ok(())
    }
    fn scatter(&mut self, nodes: &GatheredNodes<T>) -> Result<(), FluidError> {
        let (mut slots, mut vals) = (
            std::mem::take(&mut self.host_slots),
            std::mem::take(&mut self.host_vals),
        );
        slots.clear();
        vals.clear();
        for (k, i, v) in nodes.written() {
            let (a, n) = self.incoming(i, self.coords(k));
            slots.push([a as u32, n as u32]);
            // Exact: `v` is already rounded to `T`, which f32 holds.
            vals.push(v as f32);
        }
        (self.host_slots, self.host_vals) = (slots, vals);
        Ok(self.transfer(true)?)
    }
    fn field_stats(&mut self) -> Result<FieldStats, FluidError> {
        Ok(GpuLevel::field_stats(self)?)
    }
    fn download(&self, level: &mut Level<T>) -> Result<(), FluidError> {
        Ok(self.read_into(level)?)
    }
    fn upload(&mut self, level: &Level<T>) -> Result<(), FluidError> {
        if level.dims() != self.dims {
            return Err(FluidError::input(
                "GPU level",
                format!(
                    "grid {:?} cannot load a level of {:?}",
                    self.dims,
                    level.dims()
                ),
            ));
        }
        GpuLevel::upload(self, level);
        Ok(())
    }
}
