//! safetensors: any bytes give tensor views or a typed error; a file that
//! parses serializes back (as f32) to one that parses to the same tensors.
#![no_main]

use std::collections::BTreeMap;

use libfuzzer_sys::fuzz_target;
use mapit_mapper::safetensors::{parse, serialize};
use mapit_mapper::{StoreAs, Tensor, Weights};

fuzz_target!(|data: &[u8]| {
    let Ok(views) = parse(data) else { return };
    let tensors: BTreeMap<String, Tensor> = views
        .iter()
        .map(|(name, view)| (name.clone(), view.to_tensor()))
        .collect();
    let again = serialize(
        tensors.iter().map(|(k, v)| (k.as_str(), v)),
        StoreAs::F32,
        &BTreeMap::new(),
    );
    let back = parse(&again).expect("our own output parses");
    assert_eq!(back.len(), tensors.len());
    for (name, view) in &back {
        let t = view.to_tensor();
        let want = &tensors[name];
        assert_eq!(t.shape(), want.shape(), "{name}");
        // Bit-exact, NaNs included: f32 → f32 is a copy.
        let bits = |t: &Tensor| t.data().iter().map(|v| v.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&t), bits(want), "{name}");
    }
    let _ = Weights::from_safetensors(data);
});
