// LayerNorm over the last dimension (biased variance, affine), one
// workgroup per row. Mean and variance are two separate reductions (not
// E[x²] − E[x]²), which keeps f32 accuracy for rows with a large mean.

struct LayerNorm { rows: u32, d: u32, in_off: u32, out_off: u32, eps: f32, _p0: u32, _p1: u32, _p2: u32 }

@group(0) @binding(0) var<uniform> P: LayerNorm;
@group(0) @binding(1) var<storage, read> x: array<f32>;
@group(0) @binding(2) var<storage, read> g: array<f32>;
@group(0) @binding(3) var<storage, read> b: array<f32>;
@group(0) @binding(4) var<storage, read_write> y: array<f32>;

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
fn main(
    @builtin(workgroup_id) wg: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
    @builtin(local_invocation_index) li: u32,
) {
    let row = wg.y * nwg.x + wg.x;
    if (row >= P.rows) { return; }
    let src = P.in_off + row * P.d;
    let dst = P.out_off + row * P.d;
    var s = 0.0;
    for (var i = li; i < P.d; i += 256u) { s += x[src + i]; }
    let mean = reduce_sum(li, s) / f32(P.d);
    var q = 0.0;
    for (var i = li; i < P.d; i += 256u) {
        let t = x[src + i] - mean;
        q += t * t;
    }
    let inv = 1.0 / sqrt(reduce_sum(li, q) / f32(P.d) + P.eps);
    for (var i = li; i < P.d; i += 256u) {
        y[dst + i] = (x[src + i] - mean) * inv * g[i] + b[i];
    }
}
