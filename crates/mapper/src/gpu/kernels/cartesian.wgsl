// Polar → Cartesian: each BEV cell blends up to four polar samples with
// host-computed bilinear taps (the geometry u = fx·x/z + cx depends only on
// the camera, and computing it on the host keeps the frustum mask
// bit-identical to the CPU backend). Writes the full `nz × nx` map and the
// copy without the last column that the decoder reads.

struct Cart { cells: u32, nx: u32, l: u32, _p0: u32 }

@group(0) @binding(0) var<uniform> P: Cart;
@group(0) @binding(1) var<storage, read> polar: array<f32>;
// Per cell, four [polar pixel, bits of weight] pairs; weight 0 = outside.
@group(0) @binding(2) var<storage, read> taps: array<u32>;
@group(0) @binding(3) var<storage, read_write> bev: array<f32>;
@group(0) @binding(4) var<storage, read_write> cropped: array<f32>;

@compute @workgroup_size(256)
fn main(
    @builtin(workgroup_id) wg: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
    @builtin(local_invocation_index) li: u32,
) {
    let i = (wg.y * nwg.x + wg.x) * 256u + li;
    if (i >= P.cells * P.l) { return; }
    let ch = i % P.l;
    let cell = i / P.l;
    var acc = 0.0;
    for (var t = 0u; t < 4u; t++) {
        let wt = bitcast<f32>(taps[8u * cell + 2u * t + 1u]);
        if (wt != 0.0) { acc += polar[taps[8u * cell + 2u * t] * P.l + ch] * wt; }
    }
    bev[i] = acc;
    let row = cell / P.nx;
    let col = cell % P.nx;
    if (col + 1u < P.nx) { cropped[(row * (P.nx - 1u) + col) * P.l + ch] = acc; }
}
