//! Masks written by NumPy itself, as MIA's BEV stage (`np.savez_compressed`)
//! and released datasets (`np.save`) store them, read by `mapit-dataset`.

use std::path::{Path, PathBuf};
use std::process::Command;

use mapit_core::BevClass;
use mapit_dataset::mask::{decode_semantic, decode_visibility, MaskError};
use mapit_dataset::MaskFormat;

fn out_dir() -> PathBuf {
    let d = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("dataset-numpy-masks");
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn python(dir: &Path, script: &str) {
    let out = Command::new("python3")
        .arg("-c")
        .arg(script)
        .arg(dir)
        .output()
        .expect("python3 runs");
    assert!(
        out.status.success(),
        "python3 failed (numpy is installed by tests/run.sh): {}",
        String::from_utf8_lossy(&out.stderr)
    );
}

/// The pattern both sides compute: channel c of pixel (r, k) is set when
/// (7r + 3k + c) is a multiple of 5; visibility is 127 on odd rows.
fn expected(r: usize, k: usize, c: usize) -> bool {
    (7 * r + 3 * k + c).is_multiple_of(5)
}

const SCRIPT: &str = r#"
import sys, numpy as np
d = sys.argv[1]
r, k, c = np.meshgrid(np.arange(224), np.arange(224), np.arange(9), indexing="ij")
sem = (7 * r + 3 * k + c) % 5 == 0
vis = np.where(np.arange(224)[:, None] % 2 == 1, 127, 0).astype(np.uint8) * np.ones((1, 224), np.uint8)
np.savez_compressed(d + "/sem.npz", sem)
np.savez_compressed(d + "/vis.npz", vis)
np.save(d + "/sem.npy", sem)
np.save(d + "/vis.npy", vis)
np.savez_compressed(d + "/named.npz", mask=sem)
np.savez_compressed(d + "/two.npz", a=sem, b=vis)
np.savez(d + "/stored.npz", sem)
np.savez_compressed(d + "/wrong.npz", vis.astype(np.float64))
"#;

#[test]
fn npz_and_npy_from_numpy_read_the_same() {
    let d = out_dir();
    python(&d, SCRIPT);
    let read = |name: &str| std::fs::read(d.join(name)).unwrap();
    for (file, format) in [
        ("sem.npz", MaskFormat::Npz),
        ("sem.npy", MaskFormat::Npy),
        ("named.npz", MaskFormat::Npz),
        ("stored.npz", MaskFormat::Npz),
    ] {
        let m = decode_semantic(&read(file), format).unwrap_or_else(|e| panic!("{file}: {e}"));
        for r in (0..224).step_by(13) {
            for k in (0..224).step_by(11) {
                for (ch, class) in BevClass::ALL.iter().enumerate() {
                    assert_eq!(
                        m.get(r, k, *class),
                        expected(r, k, ch),
                        "{file} ({r}, {k}, {ch})"
                    );
                }
            }
        }
    }
    for (file, format) in [("vis.npz", MaskFormat::Npz), ("vis.npy", MaskFormat::Npy)] {
        let v = decode_visibility(&read(file), format).unwrap();
        assert_eq!(v.visible_count(), 112 * 224, "{file}");
    }
    // A compressed archive really is compressed: this one is deflated.
    assert!(read("sem.npz").len() < read("sem.npy").len() / 2);
    // Two arrays and none called arr_0: which one is the mask?
    assert!(matches!(
        decode_semantic(&read("two.npz"), MaskFormat::Npz),
        Err(MaskError::NoArray(names)) if names.len() == 2
    ));
    assert!(matches!(
        decode_visibility(&read("wrong.npz"), MaskFormat::Npz),
        Err(MaskError::Npy(_))
    ));
    // The format is the file's, not a guess: an .npz read as .npy is refused.
    assert!(decode_semantic(&read("sem.npz"), MaskFormat::Npy).is_err());
}
