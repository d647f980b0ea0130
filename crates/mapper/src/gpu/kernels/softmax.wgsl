// Numerically stable softmax of `rows` contiguous rows of `len` values, in
// place: one workgroup per row (attention rows are 1301 long at 512²), max
// and sum reduced through workgroup memory.

struct Softmax { rows: u32, len: u32, off: u32, _p0: u32 }

@group(0) @binding(0) var<uniform> P: Softmax;
@group(0) @binding(1) var<storage, read_write> x: array<f32>;

var<workgroup> red: array<f32, 256>;

@compute @workgroup_size(256)
fn main(
    @builtin(workgroup_id) wg: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
    @builtin(local_invocation_index) li: u32,
) {
    // The row is the same for the whole workgroup, so this early return
    // keeps the barriers below in uniform control flow.
    let row = wg.y * nwg.x + wg.x;
    if (row >= P.rows) { return; }
    let base = P.off + row * P.len;
    // The lowest finite f32, spelled as bits: Tint (Chrome) rejects the
    // decimal literal as out of range, naga rounds it.
    var m = bitcast<f32>(0xff7fffffu);
    for (var i = li; i < P.len; i += 256u) { m = max(m, x[base + i]); }
    red[li] = m;
    workgroupBarrier();
    for (var s = 128u; s > 0u; s >>= 1u) {
        if (li < s) { red[li] = max(red[li], red[li + s]); }
        workgroupBarrier();
    }
    let mx = red[0];
    workgroupBarrier();
    var sum = 0.0;
    for (var i = li; i < P.len; i += 256u) {
        let e = exp(x[base + i] - mx);
        x[base + i] = e;
        sum += e;
    }
    red[li] = sum;
    workgroupBarrier();
    for (var s = 128u; s > 0u; s >>= 1u) {
        if (li < s) { red[li] += red[li + s]; }
        workgroupBarrier();
    }
    let inv = 1.0 / red[0];
    for (var i = li; i < P.len; i += 256u) { x[base + i] *= inv; }
}
