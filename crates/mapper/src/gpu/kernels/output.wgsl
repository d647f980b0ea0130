// Channels-last decoder logits → planar (classes, Z, X) logits and their
// sigmoid probabilities.

struct Output { hw: u32, k: u32, _p0: u32, _p1: u32 }

@group(0) @binding(0) var<uniform> P: Output;
@group(0) @binding(1) var<storage, read> x: array<f32>;
@group(0) @binding(2) var<storage, read_write> logits: array<f32>;
@group(0) @binding(3) var<storage, read_write> probs: array<f32>;

@compute @workgroup_size(256)
fn main(
    @builtin(workgroup_id) wg: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
    @builtin(local_invocation_index) li: u32,
) {
    let i = (wg.y * nwg.x + wg.x) * 256u + li;
    if (i >= P.hw * P.k) { return; }
    let ch = i / P.hw;
    let p = i % P.hw;
    let v = x[p * P.k + ch];
    logits[i] = v;
    probs[i] = 1.0 / (1.0 + exp(-v));
}
