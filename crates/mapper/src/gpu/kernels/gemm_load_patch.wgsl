// Patchify of a planar `cin × in_h × in_w` image into kw × kw patches: row
// m is patch (m / out_w, m % out_w), column k is (c, ky, kx), the order of
// PyTorch's patch-embedding conv weight.
fn load_a(z: u32, m: u32, k: u32) -> f32 {
    let py = m / P.out_w;
    let px = m % P.out_w;
    let area = P.kw * P.kw;
    let ch = k / area;
    let r = k % area;
    let y = py * P.kw + r / P.kw;
    let x = px * P.kw + r % P.kw;
    return a[P.a_off + (ch * P.in_h + y) * P.in_w + x];
}
