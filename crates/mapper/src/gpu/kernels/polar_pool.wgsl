// Polar projection, step 2: f_polar[r, x, c] = Σ_y f_image[y, x, c] ·
// prob[x, r, y], one invocation per output value (channels-last output).

struct Polar { h: u32, w: u32, s: u32, nz: u32, l: u32, _p0: u32, _p1: u32, _p2: u32 }

@group(0) @binding(0) var<uniform> P: Polar;
@group(0) @binding(1) var<storage, read> feat: array<f32>;
@group(0) @binding(2) var<storage, read> prob: array<f32>;
@group(0) @binding(3) var<storage, read_write> polar: array<f32>;

@compute @workgroup_size(256)
fn main(
    @builtin(workgroup_id) wg: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
    @builtin(local_invocation_index) li: u32,
) {
    let i = (wg.y * nwg.x + wg.x) * 256u + li;
    if (i >= P.nz * P.w * P.l) { return; }
    let ch = i % P.l;
    let px = i / P.l;
    let r = px / P.w;
    let x = px % P.w;
    let pb = (x * P.nz + r) * P.h;
    var acc = 0.0;
    for (var y = 0u; y < P.h; y++) {
        acc = fma(feat[(y * P.w + x) * P.l + ch], prob[pb + y], acc);
    }
    polar[i] = acc;
}
