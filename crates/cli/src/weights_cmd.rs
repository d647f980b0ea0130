//! `mapit weights convert`: a Lightning checkpoint to compact safetensors.

use std::path::PathBuf;

use anyhow::{Context, Result};
use clap::{Args, Subcommand};
use mapit_mapper::{StoreAs, Weights};

use crate::{fsio, Verbosity};

/// `mapit weights …`
#[derive(Subcommand, Debug)]
pub enum WeightsCmd {
    /// Convert MIA's checkpoint (.ckpt) or a safetensors file to safetensors.
    Convert(ConvertArgs),
    /// Check a weights file and print the model configuration it implies.
    Inspect {
        /// A .ckpt or .safetensors file.
        file: PathBuf,
    },
}

/// Arguments of `mapit weights convert`.
#[derive(Args, Debug)]
pub struct ConvertArgs {
    /// A PyTorch Lightning .ckpt (or .safetensors).
    pub input: PathBuf,
    /// Output .safetensors file.
    #[arg(short, long)]
    pub output: PathBuf,
    /// Store as float16 (half the size; what the browser app loads).
    #[arg(long)]
    pub f16: bool,
}

pub fn run(cmd: WeightsCmd, v: Verbosity) -> Result<bool> {
    match cmd {
        WeightsCmd::Convert(a) => {
            let bytes = fsio::read(&a.input)?;
            let store = if a.f16 { StoreAs::F16 } else { StoreAs::F32 };
            let out = mapit_mapper::convert(&bytes, store)
                .with_context(|| format!("{}", a.input.display()))?;
            fsio::write_atomic(&a.output, &out)?;
            if !v.quiet {
                eprintln!(
                    "{} ({:.1} MB) → {} ({:.1} MB, {})",
                    a.input.display(),
                    bytes.len() as f64 / 1e6,
                    a.output.display(),
                    out.len() as f64 / 1e6,
                    if a.f16 { "f16" } else { "f32" }
                );
            }
        }
        WeightsCmd::Inspect { file } => {
            let bytes = fsio::read(&file)?;
            let w = Weights::from_bytes(&bytes).with_context(|| format!("{}", file.display()))?;
            println!("{}: {} tensors", file.display(), w.tensors().len());
            println!("{:#?}", w.config());
        }
    }
    Ok(true)
}
