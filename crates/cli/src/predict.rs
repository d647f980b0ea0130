//! `mapit predict`: Mapper's BEV prediction for one photo.

use std::path::PathBuf;
use std::time::Instant;

#[cfg(not(feature = "wgpu"))]
use anyhow::bail;
use anyhow::{Context, Result};
use clap::{Args, ValueEnum};
use mapit_core::npy::{self, Dtype};
use mapit_mapper::{preprocess, Camera, CpuBackend, Gravity, PreprocessOptions, Tensor, Weights};
use mapit_photo::orient::orient_pinhole;
use mapit_photo::Orientation;

use crate::{fsio, image_io, verbosity::Verbosity};

/// Compute backend.
#[derive(Clone, Copy, Debug, ValueEnum, PartialEq, Eq)]
pub enum Backend {
    /// Multi-threaded CPU.
    Cpu,
    /// GPU through wgpu (Vulkan/Metal/DX12).
    Wgpu,
}

/// Arguments of `mapit predict`.
#[derive(Args, Debug)]
pub struct PredictArgs {
    /// Weights: MIA's .ckpt or a .safetensors file.
    #[arg(long)]
    pub weights: PathBuf,
    /// The photo (JPEG or PNG). A photo whose EXIF Orientation says it is
    /// shown turned or mirrored (a phone's portrait photo) is turned upright
    /// before the model sees it.
    #[arg(long)]
    pub image: PathBuf,
    /// PINHOLE intrinsics of the photo as fx,fy,cx,cy (COLMAP convention:
    /// origin at the top-left corner of the top-left pixel), for the pixels
    /// as stored in the file, the camera's own frame; with an EXIF
    /// Orientation they are turned upright with the image.
    #[arg(long, value_parser = parse_camera)]
    pub camera: [f64; 4],
    /// Camera roll in degrees (gravity alignment).
    #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
    pub roll: f64,
    /// Camera pitch in degrees (gravity alignment).
    #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
    pub pitch: f64,
    /// Long side after resizing, in pixels (MIA trains and tests at 512).
    #[arg(long, default_value_t = mapit_mapper::INPUT_SIZE)]
    pub resize: usize,
    /// Where to compute.
    #[arg(long, value_enum, default_value = "cpu")]
    pub backend: Backend,
    /// Output directory.
    #[arg(long)]
    pub out: PathBuf,
    /// Also write the network input, image features, scale logits and
    /// logits as .npy.
    #[arg(long)]
    pub dump_intermediates: bool,
}

fn parse_camera(s: &str) -> Result<[f64; 4], String> {
    let v: Vec<f64> = s
        .split(',')
        .map(|x| {
            x.trim()
                .parse::<f64>()
                .map_err(|_| format!("{x:?} is not a number"))
        })
        .collect::<Result<_, _>>()?;
    match v.as_slice() {
        [fx, fy, cx, cy] if v.iter().all(|x| x.is_finite()) && *fx > 0.0 && *fy > 0.0 => {
            Ok([*fx, *fy, *cx, *cy])
        }
        [_, _, _, _] => Err("focal lengths must be positive and all values finite".into()),
        _ => Err(format!("expected fx,fy,cx,cy (4 numbers), got {}", v.len())),
    }
}

/// The model on the chosen backend.
enum Model {
    Cpu(Box<CpuBackend>),
    #[cfg(feature = "wgpu")]
    Gpu(Box<mapit_mapper::wgpu::GpuBackend>),
}

impl Model {
    fn new(weights: &Weights, backend: Backend) -> Result<Model> {
        match backend {
            Backend::Cpu => Ok(Model::Cpu(Box::new(CpuBackend::new(weights)))),
            #[cfg(feature = "wgpu")]
            Backend::Wgpu => {
                let gpu = pollster::block_on(mapit_mapper::wgpu::GpuBackend::from_default_adapter(
                    weights,
                ))
                .context("cannot start the wgpu backend")?;
                Ok(Model::Gpu(Box::new(gpu)))
            }
            #[cfg(not(feature = "wgpu"))]
            Backend::Wgpu => {
                bail!("this build of mapit has no wgpu backend (build with --features wgpu)")
            }
        }
    }

    fn predict(&self, input: &mapit_mapper::Preprocessed) -> Result<mapit_mapper::Prediction> {
        match self {
            Model::Cpu(m) => Ok(m.predict(input)?),
            #[cfg(feature = "wgpu")]
            Model::Gpu(m) => Ok(pollster::block_on(m.predict(input))?),
        }
    }

    fn describe(&self) -> String {
        match self {
            Model::Cpu(_) => format!("cpu, {} threads", rayon::current_num_threads()),
            #[cfg(feature = "wgpu")]
            Model::Gpu(m) => {
                let s = m.weight_storage();
                format!(
                    "wgpu, {}, {} of {} weight matrices in f16",
                    m.adapter_info().name,
                    s.f16_matrices,
                    s.matrices
                )
            }
        }
    }
}

fn tensor_npy(t: &Tensor) -> Vec<u8> {
    npy::encode_f32(t.shape(), t.data())
}

pub fn run(args: PredictArgs, v: Verbosity) -> Result<bool> {
    let stem = args
        .image
        .file_stem()
        .and_then(|s| s.to_str())
        .filter(|s| mapit_core::pose::is_safe_file_stem(s))
        .with_context(|| {
            format!(
                "{}: cannot name output files after it",
                args.image.display()
            )
        })?
        .to_string();
    let t0 = Instant::now();
    let loaded = crate::weights_cmd::load(&args.weights, v)?;
    let model = Model::new(&loaded.weights, args.backend)?;
    // The backends hold their own (packed or uploaded) copies: the mapping
    // can go.
    drop(loaded);
    let t_load = t0.elapsed();
    let photo = image_io::decode(&args.image)?;
    let (_, [fx, fy, cx, cy]) = orient_pinhole(photo.orientation, photo.stored_size, args.camera);
    let img = photo.image;
    if photo.orientation != Orientation::NoTransforms && !v.quiet {
        let (w, h) = photo.stored_size;
        eprintln!(
            "{}: EXIF orientation {} applied: stored {w}×{h}, upright {}×{}, camera {fx},{fy},{cx},{cy}",
            args.image.display(),
            photo.orientation.to_exif(),
            img.width,
            img.height,
        );
    }
    let (width, height) = (img.width as usize, img.height as usize);
    let camera = Camera {
        width,
        height,
        fx,
        fy,
        cx,
        cy,
    };
    let gravity = Some(Gravity {
        roll: args.roll,
        pitch: args.pitch,
    });
    let options = PreprocessOptions {
        target_size: args.resize,
        ..PreprocessOptions::default()
    };
    let input = preprocess(&img.data, width, height, &camera, gravity, &options)
        .with_context(|| format!("preprocessing {}", args.image.display()))?;
    let t1 = Instant::now();
    let p = model
        .predict(&input)
        .with_context(|| format!("running the model on {}", args.image.display()))?;
    let backend = model.describe();
    let t_forward = t1.elapsed();

    fsio::create_dir(&args.out)?;
    let out = |suffix: &str| -> PathBuf { args.out.join(format!("{stem}_{suffix}")) };
    let shape = p.probabilities.shape().to_vec();
    let (rows, cols) = (shape[1], shape[2]);
    fsio::write_atomic(&out("prob.npy"), &tensor_npy(&p.probabilities))?;
    let valid: Vec<u8> = p.valid.iter().map(|&b| b as u8).collect();
    fsio::write_atomic(
        &out("valid.npy"),
        &npy::encode(Dtype::Bool, &[rows, cols], &valid),
    )?;
    let png =
        mapit_bev::preview::prediction_png(p.probabilities.data(), &p.valid, rows, cols, &stem);
    fsio::write_atomic(&out("bev.png"), &png)?;
    if args.dump_intermediates {
        write_intermediates(&out, &input.image, &p)?;
    }
    if !v.quiet {
        eprintln!(
            "{}: weights {:.2} s, forward {:.2} s ({backend}) → {}",
            args.image.display(),
            t_load.as_secs_f64(),
            t_forward.as_secs_f64(),
            out("prob.npy").display()
        );
    }
    Ok(true)
}

fn write_intermediates(
    out: &dyn Fn(&str) -> PathBuf,
    preprocessed: &Tensor,
    p: &mapit_mapper::Prediction,
) -> Result<()> {
    let items: [(&str, &Tensor); 5] = [
        ("preprocessed.npy", preprocessed),
        ("network_input.npy", &p.network_input),
        ("features.npy", &p.image_features),
        ("scales.npy", &p.scale_logits),
        ("logits.npy", &p.logits),
    ];
    for (name, t) in items {
        fsio::write_atomic(&out(name), &tensor_npy(t))?;
    }
    Ok(())
}
