// The network's own preprocessing: nearest resize of the planar RGB image to
// a multiple of the patch size (source rows and columns from the host,
// PyTorch's f32 rule), then ImageNet mean/std normalisation.

struct Prep { h: u32, w: u32, nh: u32, nw: u32, mean: vec4<f32>, stdev: vec4<f32> }

@group(0) @binding(0) var<uniform> P: Prep;
@group(0) @binding(1) var<storage, read> img: array<f32>;
@group(0) @binding(2) var<storage, read> src: array<u32>;
@group(0) @binding(3) var<storage, read_write> y: array<f32>;

@compute @workgroup_size(256)
fn main(
    @builtin(workgroup_id) wg: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
    @builtin(local_invocation_index) li: u32,
) {
    let i = (wg.y * nwg.x + wg.x) * 256u + li;
    let plane = P.nh * P.nw;
    if (i >= 3u * plane) { return; }
    let ch = i / plane;
    let r = i % plane;
    let sy = src[r / P.nw];
    let sx = src[P.nh + r % P.nw];
    y[i] = (img[(ch * P.h + sy) * P.w + sx] - P.mean[ch]) / P.stdev[ch];
}
