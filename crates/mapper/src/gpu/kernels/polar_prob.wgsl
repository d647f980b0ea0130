// Polar projection, step 1: for every image column x and depth row r, the
// score of each image row y is the scale-classifier logit interpolated at
// that depth's bin (host taps, out-of-range bins weigh 0), and the
// distribution over rows is softmax(score) along y — over image rows, not
// depths. One invocation per (x, r); rows are short (36 at 512²).
//
// Output layout prob[(x·nz + r)·h + y].

struct Polar { h: u32, w: u32, s: u32, nz: u32, l: u32, _p0: u32, _p1: u32, _p2: u32 }

@group(0) @binding(0) var<uniform> P: Polar;
@group(0) @binding(1) var<storage, read> scales: array<f32>;
// Per depth: [bin0, bits of w0, bin1, bits of w1].
@group(0) @binding(2) var<storage, read> taps: array<u32>;
@group(0) @binding(3) var<storage, read_write> prob: array<f32>;

@compute @workgroup_size(256)
fn main(
    @builtin(workgroup_id) wg: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
    @builtin(local_invocation_index) li: u32,
) {
    let i = (wg.y * nwg.x + wg.x) * 256u + li;
    if (i >= P.w * P.nz) { return; }
    let x = i / P.nz;
    let r = i % P.nz;
    let b0 = taps[4u * r];
    let w0 = bitcast<f32>(taps[4u * r + 1u]);
    let b1 = taps[4u * r + 2u];
    let w1 = bitcast<f32>(taps[4u * r + 3u]);
    let base = i * P.h;
    // The lowest finite f32, spelled as bits: Tint (Chrome) rejects the
    // decimal literal as out of range, naga rounds it.
    var m = bitcast<f32>(0xff7fffffu);
    for (var y = 0u; y < P.h; y++) {
        let at = (y * P.w + x) * P.s;
        var acc = 0.0;
        if (w0 != 0.0) { acc += scales[at + b0] * w0; }
        if (w1 != 0.0) { acc += scales[at + b1] * w1; }
        prob[base + y] = acc;
        m = max(m, acc);
    }
    var sum = 0.0;
    for (var y = 0u; y < P.h; y++) {
        let e = exp(prob[base + y] - m);
        prob[base + y] = e;
        sum += e;
    }
    let inv = 1.0 / sum;
    for (var y = 0u; y < P.h; y++) { prob[base + y] *= inv; }
}
