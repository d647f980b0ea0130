// Implicit im2col of a channels-last `in_h × in_w × cin` map (row pitch
// `in_row` pixels): row m is output pixel (m / out_w, m % out_w), column k
// is tap (ky, kx) and channel c in the (ky, kx, c) order the weights are
// packed in. Padding reads as zero. This avoids materialising the im2col
// matrix (63 MB for the decoder's first 7×7 conv).
fn load_a(z: u32, m: u32, k: u32) -> f32 {
    let oy = m / P.out_w;
    let ox = m % P.out_w;
    let tap = k / P.cin;
    let ch = k % P.cin;
    let iy = i32(oy * P.stride + tap / P.kw) - i32(P.pad);
    let ix = i32(ox * P.stride + tap % P.kw) - i32(P.pad);
    if (iy < 0 || ix < 0 || iy >= i32(P.in_h) || ix >= i32(P.in_w)) {
        return 0.0;
    }
    return a[P.a_off + (u32(iy) * P.in_row + u32(ix)) * P.cin + ch];
}
