// Applies InstanceNorm statistics in place, optionally followed by ReLU
// (segmentation head) or a skip addition (UpsamplingAdd without resize).

struct Apply { len: u32, c: u32, relu: u32, add_skip: u32 }

@group(0) @binding(0) var<uniform> P: Apply;
@group(0) @binding(1) var<storage, read_write> x: array<f32>;
@group(0) @binding(2) var<storage, read> stats: array<f32>;
@group(0) @binding(3) var<storage, read> skip: array<f32>;

@compute @workgroup_size(256)
fn main(
    @builtin(workgroup_id) wg: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
    @builtin(local_invocation_index) li: u32,
) {
    let i = (wg.y * nwg.x + wg.x) * 256u + li;
    if (i >= P.len) { return; }
    let ch = i % P.c;
    var v = (x[i] - stats[2u * ch]) * stats[2u * ch + 1u];
    if (P.relu != 0u) { v = max(v, 0.0); }
    if (P.add_skip != 0u) { v += skip[i]; }
    x[i] = v;
}
