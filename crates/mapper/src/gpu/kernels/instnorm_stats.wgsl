// InstanceNorm statistics of a channels-last `hw × c` map: one workgroup
// per channel writes (mean, 1/√(var + eps)), two-pass like the CPU.

struct Stats { hw: u32, c: u32, eps: f32, _p0: u32 }

@group(0) @binding(0) var<uniform> P: Stats;
@group(0) @binding(1) var<storage, read> x: array<f32>;
@group(0) @binding(2) var<storage, read_write> stats: array<f32>;

var<workgroup> red: array<f32, 256>;

fn reduce_sum(li: u32, v: f32) -> f32 {
    red[li] = v;
    workgroupBarrier();
    for (var s = 128u; s > 0u; s >>= 1u) {
        if (li < s) { red[li] += red[li + s]; }
        workgroupBarrier();
    }
    let total = red[0];
    workgroupBarrier();
    return total;
}

@compute @workgroup_size(256)
fn main(@builtin(workgroup_id) wg: vec3<u32>, @builtin(local_invocation_index) li: u32) {
    let ch = wg.x;
    if (ch >= P.c) { return; }
    var s = 0.0;
    for (var p = li; p < P.hw; p += 256u) { s += x[p * P.c + ch]; }
    let mean = reduce_sum(li, s) / f32(P.hw);
    var q = 0.0;
    for (var p = li; p < P.hw; p += 256u) {
        let t = x[p * P.c + ch] - mean;
        q += t * t;
    }
    let var_ = reduce_sum(li, q) / f32(P.hw);
    if (li == 0u) {
        stats[2u * ch] = mean;
        stats[2u * ch + 1u] = 1.0 / sqrt(var_ + P.eps);
    }
}
