//! The WGSL sources: the copy probe, and the stream–collide kernel generated from the velocity
//! set of [`crate::lattice`] so that the GPU cannot disagree with the CPU on a direction.
//!
//! The generated kernel is flat: 19 loads, the collision of eqs. 6–7 (`collide.wgsl`, the
//! same arithmetic as [`crate::collision::collide`]), 19 stores, one node per thread, no
//! loops or arrays indexed at run time, so every population lives in a register.

use super::storage::GpuStored;
use crate::lattice::{opposite, C, Q};
use std::fmt::Write;

/// Copies `src` into `dst`, one vec4 per thread.
pub const COPY: &str = r#"
@group(0) @binding(0) var<storage, read> src: array<vec4<f32>>;
@group(0) @binding(1) var<storage, read_write> dst: array<vec4<f32>>;

@compute @workgroup_size(128)
fn main(@builtin(workgroup_id) wid: vec3<u32>, @builtin(local_invocation_index) lid: u32,
        @builtin(num_workgroups) nwg: vec3<u32>) {
    let i = (wid.y * nwg.x + wid.x) * 128u + lid;
    if (i < arrayLength(&src)) {
        dst[i] = src[i];
    }
}
"#;

/// The AA stream–collide kernel (crate::kernel::aa's two parities) for a periodic box: the
/// pipeline constant `ODD` picks the parity. An even step reads f_i at x from array i and
/// writes f_i* back at x into array ī; an odd step reads f_i at x from array ī at x − c_i and
/// writes f_i* into array i at x + c_i. Each thread owns the locations it reads, so there is
/// no race and no second copy.
/// `T` is the storage format: its loads widen to f32 and its stores round from it.
pub fn stream_collide<T: GpuStored>() -> String {
    let mut s = header::<T>();
    s.push_str(
        r#"
@compute @workgroup_size(128)
fn main(@builtin(workgroup_id) wid: vec3<u32>, @builtin(local_invocation_index) lid: u32,
        @builtin(num_workgroups) nwg: vec3<u32>) {
    let cell = (wid.y * nwg.x + wid.x) * 128u + lid;
    if (cell >= p.n) {
        return;
    }
"#,
    );
    push_loads::<T>(&mut s);
    s.push_str("    let h = collide(g);\n    if (ODD) {\n");
    for (q, &c) in C.iter().enumerate() {
        let v = T::wgsl_store(&format!("h[{q}]"));
        writeln!(s, "        pop{q}[{}] = {v};", at(c)).unwrap();
    }
    s.push_str("    } else {\n");
    for q in 0..Q {
        let v = T::wgsl_store(&format!("h[{q}]"));
        writeln!(s, "        pop{}[cell] = {v};", opposite(q)).unwrap();
    }
    s.push_str("    }\n}\n");
    s
}

/// The bindings of a level's kernels up to the parameters, `collide.wgsl` (the `Params`
/// block and the collision) and the parity constant `ODD`.
fn header<T: GpuStored>() -> String {
    let mut s = String::new();
    if T::NEEDS_F16 {
        s.push_str("enable f16;\n");
    }
    for q in 0..Q {
        writeln!(
            s,
            "@group(0) @binding({q}) var<storage, read_write> pop{q}: array<{}>;",
            T::WGSL
        )
        .unwrap();
    }
    writeln!(s, "@group(0) @binding({Q}) var<uniform> p: Params;").unwrap();
    s.push_str(include_str!("collide.wgsl"));
    s.push_str("\noverride ODD: bool = false;\n");
    s
}

/// The node index at offset d from x, in the coordinates [`push_loads`] defines.
fn at(d: [i32; 3]) -> String {
    format!("x{} + nx * (y{} + ny * z{})", d[0] + 1, d[1] + 1, d[2] + 1)
}

/// WGSL loading node `cell`'s 19 incoming populations into `g` (f32) at the parity `ODD`: an
/// even step reads f_i at x from array i; an odd step reads array ī at x − c_i.
fn push_loads<T: GpuStored>(s: &mut String) {
    s.push_str(
        r#"    let nx = p.nx;
    let ny = p.ny;
    let nz = p.nz;
    let x1 = cell % nx;
    let y1 = (cell / nx) % ny;
    let z1 = cell / (nx * ny);
    // The periodic neighbours' coordinates: 0 is x − 1, 1 is x, 2 is x + 1.
    let x0 = select(x1 - 1u, nx - 1u, x1 == 0u);
    let x2 = select(x1 + 1u, 0u, x1 + 1u == nx);
    let y0 = select(y1 - 1u, ny - 1u, y1 == 0u);
    let y2 = select(y1 + 1u, 0u, y1 + 1u == ny);
    let z0 = select(z1 - 1u, nz - 1u, z1 == 0u);
    let z2 = select(z1 + 1u, 0u, z1 + 1u == nz);
    var g: array<f32, 19>;
    if (ODD) {
"#,
    );
    for (q, &c) in C.iter().enumerate() {
        let e = format!("pop{}[{}]", opposite(q), at(c.map(|v| -v)));
        writeln!(s, "        g[{q}] = {};", T::wgsl_load(&e)).unwrap();
    }
    s.push_str("    } else {\n");
    for q in 0..Q {
        writeln!(
            s,
            "        g[{q}] = {};",
            T::wgsl_load(&format!("pop{q}[cell]"))
        )
        .unwrap();
    }
    s.push_str("    }\n");
}

/// The field sweep of [`crate::moments`] on the device: per workgroup of 128 nodes, Σ ρu =
/// Σ (j + F/2) and the largest u² (into `partial`, f32), and the first node whose ρ or u² is
/// not finite or whose u² exceeds `MACH2` (into `bad`, 0xFFFFFFFF for none). The host sums
/// the groups in order in f64. Not-finite is tested on the bits: WGSL may assume no NaN in
/// comparisons.
pub fn field_stats<T: GpuStored>(mach2: f64) -> String {
    let mut s = header::<T>();
    let (partial, bad) = (Q + 4, Q + 5);
    writeln!(
        s,
        "@group(0) @binding({partial}) var<storage, read_write> partial: array<vec4<f32>>;\n\
         @group(0) @binding({bad}) var<storage, read_write> bad: array<u32>;\n\
         const MACH2: f32 = {:?};",
        mach2 as f32
    )
    .unwrap();
    s.push_str(
        r#"var<workgroup> wm: array<vec4<f32>, 128>;
var<workgroup> wb: array<u32, 128>;

fn not_finite(v: f32) -> bool {
    return (bitcast<u32>(v) & 0x7f800000u) == 0x7f800000u;
}

@compute @workgroup_size(128)
fn main(@builtin(workgroup_id) wid: vec3<u32>, @builtin(local_invocation_index) lid: u32,
        @builtin(num_workgroups) nwg: vec3<u32>) {
    let group = wid.y * nwg.x + wid.x;
    let cell = group * 128u + lid;
    var m = vec4<f32>(0.0);
    var b = 0xffffffffu;
    if (cell < p.n) {
"#,
    );
    let mut loads = String::new();
    push_loads::<T>(&mut loads);
    for line in loads.lines() {
        writeln!(s, "    {line}").unwrap();
    }
    s.push_str(
        r#"        var d = 0.0;
        for (var i = 0u; i < 19u; i++) {
            d += g[i];
        }
"#,
    );
    // j = Σ c_i g_i, from the velocity set.
    for (a, name) in ["jx", "jy", "jz"].iter().enumerate() {
        let mut e = String::new();
        for (q, c) in C.iter().enumerate() {
            match c[a] {
                1 => write!(e, " + g[{q}]").unwrap(),
                -1 => write!(e, " - g[{q}]").unwrap(),
                _ => {}
            }
        }
        writeln!(s, "        let {name} = 0.0{e};").unwrap();
    }
    s.push_str(
        r#"        let rho = 1.0 + d;
        let mom = vec3<f32>(jx + 0.5 * p.fx, jy + 0.5 * p.fy, jz + 0.5 * p.fz);
        let u = mom / rho;
        let u2 = dot(u, u);
        m = vec4<f32>(mom, u2);
        if (not_finite(rho) || not_finite(u2) || u2 > MACH2) {
            b = cell;
        }
    }
    wm[lid] = m;
    wb[lid] = b;
    workgroupBarrier();
    for (var h = 64u; h > 0u; h = h >> 1u) {
        if (lid < h) {
            let o = wm[lid + h];
            wm[lid] = vec4<f32>(wm[lid].xyz + o.xyz, max(wm[lid].w, o.w));
            wb[lid] = min(wb[lid], wb[lid + h]);
        }
        workgroupBarrier();
    }
    if (lid == 0u) {
        partial[group] = wm[0];
        bad[group] = wb[0];
    }
}
"#,
    );
    s
}

/// The gather and scatter kernels of the boundary's host round trip ([`crate::device`]):
/// thread k moves one population between array `slots[k].x` at node `slots[k].y` and
/// `vals[k]` (f32, exact for every stored format), for k < `count.x`. `gather` reads the
/// arrays, `scatter` writes them; the bindings follow the stream–collide kernel's (one bind
/// group serves all three).
pub fn gather_scatter<T: GpuStored>() -> String {
    let mut s = String::new();
    if T::NEEDS_F16 {
        s.push_str("enable f16;\n");
    }
    for q in 0..Q {
        writeln!(
            s,
            "@group(0) @binding({q}) var<storage, read_write> pop{q}: array<{}>;",
            T::WGSL
        )
        .unwrap();
    }
    let (slots, vals, count) = (Q + 1, Q + 2, Q + 3);
    writeln!(
        s,
        "@group(0) @binding({slots}) var<storage, read> slots: array<vec2<u32>>;\n\
         @group(0) @binding({vals}) var<storage, read_write> vals: array<f32>;\n\
         @group(0) @binding({count}) var<uniform> count: vec4<u32>;"
    )
    .unwrap();
    for (name, write) in [("gather", false), ("scatter", true)] {
        writeln!(
            s,
            "\n@compute @workgroup_size(128)\n\
             fn {name}(@builtin(workgroup_id) wid: vec3<u32>, \
             @builtin(local_invocation_index) lid: u32, \
             @builtin(num_workgroups) nwg: vec3<u32>) {{\n\
             \x20   let k = (wid.y * nwg.x + wid.x) * 128u + lid;\n\
             \x20   if (k >= count.x) {{\n        return;\n    }}\n\
             \x20   let s = slots[k];\n\
             \x20   switch s.x {{"
        )
        .unwrap();
        for q in 0..Q {
            let body = if write {
                format!("pop{q}[s.y] = {};", T::wgsl_store("vals[k]"))
            } else {
                format!("vals[k] = {};", T::wgsl_load(&format!("pop{q}[s.y]")))
            };
            writeln!(s, "        case {q}u: {{ {body} }}").unwrap();
        }
        s.push_str("        default: {}\n    }\n}\n");
    }
    s
}
