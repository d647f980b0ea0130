// A is a strided matrix view: A[m, k] = a[a_off + z·a_sz + m·a_sm + k·a_sk].
fn load_a(z: u32, m: u32, k: u32) -> f32 {
    return a[P.a_off + z * P.a_sz + m * P.a_sm + k * P.a_sk];
}
