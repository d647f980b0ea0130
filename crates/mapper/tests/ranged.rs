//! Reading a checkpoint by byte ranges, on a real `torch.save` archive laid
//! out as training leaves it (`weights_trained.ckpt`: fp32 state_dict, then
//! Adam's moments, twice as large). The figures the budget is checked
//! against come from torch and Python's `zipfile`
//! (`weights_trained.json`), not from the reader.

mod common;

use common::{assert_same, read, read_ranged};
use mapit_mapper::ranged::{FIRST_TAIL_BYTES, MAX_RANGE_BYTES};
use mapit_mapper::{RangedCheckpoint, Weights};

struct Budget {
    file_bytes: u64,
    central_directory_offset: u64,
    data_pkl_bytes: u64,
    state_dict_storage_bytes: u64,
    optimizer_storage_bytes: u64,
}

fn budget() -> Budget {
    let v: serde_json::Value = serde_json::from_slice(&read("weights_trained.json")).unwrap();
    let n = |k: &str| v[k].as_u64().unwrap_or_else(|| panic!("{k}"));
    Budget {
        file_bytes: n("file_bytes"),
        central_directory_offset: n("central_directory_offset"),
        data_pkl_bytes: n("data_pkl_bytes"),
        state_dict_storage_bytes: n("state_dict_storage_bytes"),
        optimizer_storage_bytes: n("optimizer_storage_bytes"),
    }
}

#[test]
fn ranged_reading_fetches_the_state_dict_and_not_the_optimizer_state() {
    let file = read("weights_trained.ckpt");
    let b = budget();
    assert_eq!(file.len() as u64, b.file_bytes);
    // The optimizer state is the bulk of the file, as in MIA's checkpoint.
    assert!(b.optimizer_storage_bytes > b.state_dict_storage_bytes);

    let (ranged, asked, transferred, state_dict) = read_ranged(&file);
    let full = Weights::from_bytes(&file).unwrap();
    assert_same(&ranged, &full, "ranged vs whole file");
    // The same values as the safetensors the reference wrote (fp16-exact).
    let st = Weights::from_bytes(&read("weights.safetensors")).unwrap();
    assert_same(&ranged, &st, "ranged vs safetensors");

    // What is needed: the end of the archive (end records and central
    // directory), data.pkl and the state_dict's storages, each with its
    // local header and torch's 64-byte alignment padding.
    let directory = b.file_bytes - b.central_directory_offset;
    let needed = directory + b.data_pkl_bytes + b.state_dict_storage_bytes;
    eprintln!(
        "file {} B, state_dict storages {} B, optimizer {} B; transferred {} B in {} ranges \
         ({:.2} % over what is needed, {:.2} % of the file)",
        b.file_bytes,
        b.state_dict_storage_bytes,
        b.optimizer_storage_bytes,
        transferred,
        asked.len(),
        100.0 * (transferred as f64 / needed as f64 - 1.0),
        100.0 * transferred as f64 / b.file_bytes as f64
    );
    assert!(
        transferred as f64 <= needed as f64 * 1.01,
        "{transferred} B transferred, {needed} B needed"
    );
    assert_eq!(
        transferred,
        asked.iter().map(|r| r.end - r.start).sum::<u64>()
    );
    // Never a byte of the optimizer's moments: everything fetched besides
    // the end of the file and the pickle is state_dict storage.
    assert!(transferred < b.state_dict_storage_bytes + b.optimizer_storage_bytes / 10);
    assert!(state_dict >= b.state_dict_storage_bytes);
    // Three rounds: the tail, data.pkl, the storages merged into ranges.
    assert_eq!(asked[0].end, b.file_bytes);
    assert!(asked.iter().all(|r| r.end - r.start <= MAX_RANGE_BYTES));
    assert!(asked.len() <= 6, "{asked:?}");
}

#[test]
fn ranged_and_whole_reads_agree_on_every_golden_checkpoint() {
    for name in ["weights.ckpt", "weights_trained.ckpt"] {
        let file = read(name);
        let (ranged, ..) = read_ranged(&file);
        assert_same(&ranged, &Weights::from_bytes(&file).unwrap(), name);
    }
    // A partial checkpoint fails the same way by either road.
    let file = read("partial_protocol4.pt");
    let mut r = RangedCheckpoint::new(file.len() as u64);
    while !r.is_complete() {
        for w in r.wanted().to_vec() {
            r.supply(w.clone(), file[w.start as usize..w.end as usize].to_vec())
                .unwrap();
        }
    }
    let ranged = r.finish().unwrap_err().to_string();
    let whole = Weights::from_bytes(&file).unwrap_err().to_string();
    assert_eq!(ranged, whole);
}

#[test]
fn a_directory_larger_than_the_first_request_is_read_back() {
    // MIA's ViT-B checkpoint has a central directory of tens of KiB; the
    // golden one is 29 KiB, more than the first request's 8 KiB, so the
    // reader asks once more for the rest, and only for the rest.
    let file = read("weights_trained.ckpt");
    let b = budget();
    assert!(b.file_bytes - b.central_directory_offset > FIRST_TAIL_BYTES);
    let (_, asked, ..) = read_ranged(&file);
    assert_eq!(asked[0].start, b.file_bytes - FIRST_TAIL_BYTES);
    assert_eq!(asked[1], b.central_directory_offset..asked[0].start);
}

#[test]
fn truncated_or_corrupted_answers_are_errors_not_panics() {
    let file = read("weights_trained.ckpt");
    // Every byte of a wanted range flipped in turn would take long; flip
    // a spread of them in each round instead, and cut each round short.
    for round in 0..3 {
        for step in [1usize, 7, 61, 997] {
            let mut r = RangedCheckpoint::new(file.len() as u64);
            let mut n = 0;
            let mut failed = false;
            'drive: while !r.is_complete() {
                for w in r.wanted().to_vec() {
                    let mut bytes = file[w.start as usize..w.end as usize].to_vec();
                    if n == round {
                        for i in (0..bytes.len()).step_by(step.max(bytes.len() / 64)) {
                            bytes[i] ^= 0x5a;
                        }
                    }
                    if r.supply(w, bytes).is_err() {
                        failed = true;
                        break 'drive;
                    }
                }
                n += 1;
            }
            if !failed {
                let _ = r.finish();
            }
        }
    }
    let mut r = RangedCheckpoint::new(file.len() as u64);
    let w = r.wanted()[0].clone();
    assert!(r
        .supply(
            w.clone(),
            file[w.start as usize..w.end as usize - 1].to_vec()
        )
        .is_err());
}
