//! `mapit weights convert`: a Lightning checkpoint, local or by URL, to
//! compact safetensors.

use std::path::{Path, PathBuf};

use anyhow::Result;
use clap::{Args, Subcommand};
use indicatif::{ProgressBar, ProgressStyle};
use mapit_mapper::{StoreAs, Weights};

use crate::{download, fsio, verbosity::Verbosity, weights_file};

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
    #[arg(required_unless_present = "from_url", conflicts_with = "from_url")]
    pub input: Option<PathBuf>,
    /// Read the checkpoint from this URL instead (e.g. MIA's release,
    /// `https://huggingface.co/mapitanywhere/mapper/resolve/main/…`) with
    /// HTTP Range requests: only the archive's directory, `data.pkl` and the
    /// state_dict's storages are downloaded, never the optimizer state. A
    /// server without range support sends the whole file, which works too.
    #[arg(long, value_name = "URL")]
    pub from_url: Option<String>,
    /// Output .safetensors file.
    #[arg(short, long)]
    pub output: PathBuf,
    /// Store as float16 (half the size; what the browser app loads).
    #[arg(long)]
    pub f16: bool,
}

/// One warning on stderr naming the tensors of `source` that the
/// architecture does not read (MIA's legacy confidence head is dropped
/// without one); printed also with `--quiet`.
fn warn_ignored(source: &str, weights: &Weights) {
    if let Some(w) = weights.ignored_warning() {
        eprintln!("warning: {source}: {w}");
    }
}

/// Maps and loads the weights file at `path` ([`weights_file::load`]),
/// warns about the tensors it ignores ([`warn_ignored`]) and, with `-v`,
/// says how long the load took and how much is used in place.
pub fn load(path: &Path, v: Verbosity) -> Result<weights_file::Loaded> {
    let loaded = weights_file::load(path)?;
    let name = path.display();
    warn_ignored(&name.to_string(), &loaded.weights);
    if v.verbose > 0 && !v.quiet {
        eprintln!("{name}: {}", loaded.summary());
    }
    Ok(loaded)
}

pub fn run(cmd: WeightsCmd, v: Verbosity) -> Result<bool> {
    match cmd {
        WeightsCmd::Convert(a) => {
            let store = if a.f16 { StoreAs::F16 } else { StoreAs::F32 };
            let kind = if a.f16 { "f16" } else { "f32" };
            match (&a.input, &a.from_url) {
                (Some(input), _) => {
                    let loaded = load(input, v)?;
                    let out = loaded.weights.to_safetensors(store);
                    fsio::write_atomic(&a.output, &out)?;
                    if !v.quiet {
                        eprintln!(
                            "{} ({:.1} MB) → {} ({:.1} MB, {kind})",
                            input.display(),
                            loaded.file_len as f64 / 1e6,
                            a.output.display(),
                            out.len() as f64 / 1e6,
                        );
                    }
                }
                (None, Some(url)) => {
                    let bar = if v.quiet {
                        ProgressBar::hidden()
                    } else {
                        ProgressBar::new_spinner()
                    };
                    bar.set_style(
                        ProgressStyle::with_template(
                            "{spinner} {bar:40} {decimal_bytes}/{decimal_total_bytes} of the state_dict  {decimal_bytes_per_sec}",
                        )
                        .expect("valid template"),
                    );
                    let fetched = download::fetch_checkpoint(url, &mut |done, total| {
                        if let Some(t) = total {
                            bar.set_length(t);
                        }
                        bar.set_position(done);
                    })?;
                    bar.finish_and_clear();
                    warn_ignored(url, &fetched.weights);
                    let out = fetched.weights.to_safetensors(store);
                    fsio::write_atomic(&a.output, &out)?;
                    if !v.quiet {
                        eprintln!(
                            "{url}: {:.1} MB of a {:.1} MB checkpoint in {} requests ({}) → {} ({:.1} MB, {kind})",
                            fetched.transferred as f64 / 1e6,
                            fetched.file_len as f64 / 1e6,
                            fetched.requests,
                            if fetched.ranged {
                                "ranges"
                            } else {
                                "no range support: the whole file"
                            },
                            a.output.display(),
                            out.len() as f64 / 1e6,
                        );
                    }
                }
                (None, None) => unreachable!("clap requires one of them"),
            }
        }
        WeightsCmd::Inspect { file } => {
            let loaded = load(&file, v)?;
            let w = &loaded.weights;
            println!("{}: {} tensors", file.display(), w.tensors().len());
            println!("{:#?}", w.config());
        }
    }
    Ok(true)
}
