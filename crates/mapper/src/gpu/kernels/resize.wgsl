// Bilinear resize (align_corners=False) of a channels-last map, optionally
// adding a skip map. Sample positions come from the host (`table`: per
// output row then per output column, [i0, i1, bits of λ]) so they are computed in
// exactly the CPU backend's arithmetic.

struct Resize { oh: u32, ow: u32, c: u32, w: u32, add_skip: u32, _p0: u32, _p1: u32, _p2: u32 }

@group(0) @binding(0) var<uniform> P: Resize;
@group(0) @binding(1) var<storage, read> x: array<f32>;
@group(0) @binding(2) var<storage, read> table: array<u32>;
@group(0) @binding(3) var<storage, read> skip: array<f32>;
@group(0) @binding(4) var<storage, read_write> y: array<f32>;

@compute @workgroup_size(256)
fn main(
    @builtin(workgroup_id) wg: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
    @builtin(local_invocation_index) li: u32,
) {
    let i = (wg.y * nwg.x + wg.x) * 256u + li;
    if (i >= P.oh * P.ow * P.c) { return; }
    let k = i % P.c;
    let px = i / P.c;
    let oy = px / P.ow;
    let ox = px % P.ow;
    let ty = 3u * oy;
    let tx = 3u * (P.oh + ox);
    let y0 = table[ty];
    let y1 = table[ty + 1u];
    let ly = bitcast<f32>(table[ty + 2u]);
    let x0 = table[tx];
    let x1 = table[tx + 1u];
    let lx = bitcast<f32>(table[tx + 2u]);
    let va = x[(y0 * P.w + x0) * P.c + k];
    let vb = x[(y0 * P.w + x1) * P.c + k];
    let vc = x[(y1 * P.w + x0) * P.c + k];
    let vd = x[(y1 * P.w + x1) * P.c + k];
    let wy0 = 1.0 - ly;
    let wx0 = 1.0 - lx;
    var v = wy0 * (wx0 * va + lx * vb) + ly * (wx0 * vc + lx * vd);
    if (P.add_skip != 0u) { v += skip[i]; }
    y[i] = v;
}
