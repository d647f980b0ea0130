//! The pickle VM on raw bytes (a checkpoint's `data.pkl`): any bytes give a
//! value or a `PickleError` naming the byte offset, never a panic, a stack
//! overflow, a runaway allocation or (LeakSanitizer) a leaked cycle once the
//! value is unlinked as `Weights::from_checkpoint` does.
#![no_main]

use libfuzzer_sys::fuzz_target;
use mapit_mapper::pickle;

fuzz_target!(|data: &[u8]| {
    match pickle::load(data) {
        Ok(root) => {
            let _ = pickle::state_dict_tensors(&root);
            pickle::unlink(&root);
        }
        Err(e) => assert!(e.offset <= data.len(), "{e} past the end ({})", data.len()),
    }
});
