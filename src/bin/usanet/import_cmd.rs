//! `usanet import r3d|tum|isdf INPUT --out DIR` and `usanet export r3d|tum|isdf DATASET --out
//! PATH`: real scans in, and our datasets out in the same formats.

use std::path::PathBuf;

use anyhow::Context;
use clap::{Args, Subcommand, ValueEnum};
use usanet::import::{
    CameraConvention, ImportOptions, ImportSummary, Semantics, WorldUp, export_isdf, export_r3d,
    export_tum, import_isdf, import_r3d, import_tum,
};
use usanet::sensor::DatasetReader;

/// World up axis of the input.
#[derive(Clone, Copy, Debug, ValueEnum)]
pub enum UpArg {
    /// +Z is up.
    Z,
    /// +Y is up.
    Y,
    /// Estimated from the cameras (their image-right axes are horizontal).
    Auto,
}

/// Camera convention of the input poses.
#[derive(Clone, Copy, Debug, ValueEnum)]
pub enum CameraArg {
    /// x right, y down, z forward.
    Opencv,
    /// x right, y up, looking down -z (ARKit).
    Opengl,
}

/// Options every importer takes.
#[derive(Args, Debug)]
pub struct CommonArgs {
    /// The input (`.r3d` file, or the sequence folder).
    pub input: PathBuf,
    /// Output dataset folder (written atomically).
    #[arg(long)]
    pub out: PathBuf,
    /// Folder of per-frame instance-id PNGs (with --labels); geometry only without it.
    #[arg(long, requires = "labels")]
    pub masks: Option<PathBuf>,
    /// Label table JSON for --masks: {"1": "sofa", "2": {"label": "chair"}}.
    #[arg(long, requires = "masks")]
    pub labels: Option<PathBuf>,
    /// Per-instance feature vectors for --masks: a float32 .npy of shape [N, D], row i-1 the
    /// target embedding of instance id i (used instead of the labels' text embeddings).
    #[arg(long, requires = "masks")]
    pub instance_features: Option<PathBuf>,
    /// Folder of per-frame float32 .npy feature images [H', W', D] (named like masks), used as
    /// the semantic targets after quantising to at most --feature-classes classes.
    #[arg(long, conflicts_with = "masks")]
    pub pixel_features: Option<PathBuf>,
    /// The most feature classes of --pixel-features.
    #[arg(long, default_value_t = 256, requires = "pixel_features")]
    pub feature_classes: usize,
    /// The dimension the feature vectors must have (the map's text-embedding dimension: 384
    /// for the default MiniLM encoder); any when not given (training checks it).
    #[arg(long)]
    pub feature_dim: Option<usize>,
    /// World up axis (default: the format's: r3d y, tum and isdf auto).
    #[arg(long, value_enum)]
    pub world_up: Option<UpArg>,
    /// Camera convention of the poses (default: the format's: r3d opengl, tum and isdf opencv).
    #[arg(long, value_enum)]
    pub camera: Option<CameraArg>,
    /// Keep every N-th frame.
    #[arg(long, default_value_t = 1)]
    pub stride: usize,
    /// Keep at most this many frames.
    #[arg(long)]
    pub max_frames: Option<usize>,
    /// Replace an existing dataset at --out.
    #[arg(long)]
    pub force: bool,
}

/// `usanet import ...`.
#[derive(Subcommand, Debug)]
pub enum ImportCommand {
    /// A Record3D `.r3d` file (iPhone / iPad LiDAR scan).
    R3d {
        #[command(flatten)]
        common: CommonArgs,
        /// Keep depth of at least this confidence (0 low, 1 medium, 2 high).
        #[arg(long, default_value_t = 2)]
        min_confidence: u8,
    },
    /// A TUM RGB-D sequence folder (rgb.txt, depth.txt, groundtruth.txt).
    Tum {
        #[command(flatten)]
        common: CommonArgs,
        /// Pinhole fx,fy,cx,cy in OpenCV pixels (default: the Freiburg camera in the folder
        /// name, else camera.json, else 525,525,319.5,239.5).
        #[arg(long)]
        pinhole: Option<String>,
    },
    /// An iSDF / Replica sequence folder (traj.txt, results/frame*, results/depth*).
    Isdf {
        #[command(flatten)]
        common: CommonArgs,
        /// The sequence's camera JSON (default: the one *.json in the folder with a camera).
        #[arg(long)]
        config: Option<PathBuf>,
    },
}

/// Output format of `usanet export`.
#[derive(Clone, Copy, Debug, ValueEnum)]
pub enum ExportFormat {
    /// A Record3D `.r3d` file.
    R3d,
    /// A TUM RGB-D folder.
    Tum,
    /// An iSDF sequence folder.
    Isdf,
}

/// `usanet export FORMAT DATASET --out PATH`.
#[derive(Args, Debug)]
pub struct ExportArgs {
    /// The format to write.
    #[arg(value_enum)]
    pub format: ExportFormat,
    /// A dataset folder (`usanet capture` or `usanet import`).
    pub dataset: PathBuf,
    /// Output file (r3d) or folder (tum, isdf); must not exist.
    #[arg(long)]
    pub out: PathBuf,
}

fn options(c: &CommonArgs) -> ImportOptions {
    ImportOptions {
        semantics: match (&c.masks, &c.labels, &c.pixel_features) {
            (Some(dir), Some(labels), _) => Semantics::Masks {
                dir: dir.clone(),
                labels: labels.clone(),
                features: c.instance_features.clone(),
            },
            (_, _, Some(dir)) => Semantics::PixelFeatures {
                dir: dir.clone(),
                max_classes: c.feature_classes,
            },
            _ => Semantics::None,
        },
        feature_dim: c.feature_dim,
        world_up: c.world_up.map(|u| match u {
            UpArg::Z => WorldUp::Z,
            UpArg::Y => WorldUp::Y,
            UpArg::Auto => WorldUp::Auto,
        }),
        camera: c.camera.map(|c| match c {
            CameraArg::Opencv => CameraConvention::OpenCv,
            CameraArg::Opengl => CameraConvention::OpenGl,
        }),
        stride: c.stride,
        max_frames: c.max_frames,
        force: c.force,
        ..ImportOptions::default()
    }
}

fn report(s: &ImportSummary, out: &std::path::Path) {
    eprintln!("wrote {} frames to {}", s.frames, out.display());
    eprintln!("assumed: {}", s.pose_convention);
    eprintln!(
        "input up direction turned to +Z: ({:.3}, {:.3}, {:.3})",
        s.input_up.x, s.input_up.y, s.input_up.z
    );
    if s.check.pairs == 0 {
        eprintln!("pose check: no two frames far enough apart to compare");
    } else {
        eprintln!(
            "pose check: {} frame pairs, {} points: median depth disagreement {:.3} m, {:.0} % agree",
            s.check.pairs,
            s.check.points,
            s.check.median_error_m,
            100.0 * s.check.agreement
        );
        if !s.check.fits() {
            eprintln!(
                "warning: consecutive frames disagree; the poses may use another convention \
                 (try --camera / --world-up)"
            );
        }
    }
    if s.objects == 0 {
        eprintln!("semantics: none (geometry only; the map's semantic head will train on nothing)");
    } else {
        eprintln!("semantics: {} objects", s.objects);
    }
}

/// Runs `usanet import`.
pub fn run_import(cmd: ImportCommand) -> anyhow::Result<()> {
    let (summary, out) = match cmd {
        ImportCommand::R3d {
            common,
            min_confidence,
        } => {
            let o = ImportOptions {
                min_confidence,
                ..options(&common)
            };
            (import_r3d(&common.input, &common.out, &o)?, common.out)
        }
        ImportCommand::Tum { common, pinhole } => {
            let pinhole = pinhole
                .map(|s| -> anyhow::Result<[f32; 4]> {
                    let v: Vec<f32> = s
                        .split(',')
                        .map(|x| x.trim().parse::<f32>())
                        .collect::<Result<_, _>>()
                        .with_context(|| format!("--pinhole {s:?}: expected fx,fy,cx,cy"))?;
                    <[f32; 4]>::try_from(v)
                        .map_err(|_| anyhow::anyhow!("--pinhole {s:?}: expected 4 numbers"))
                })
                .transpose()?;
            let o = ImportOptions {
                pinhole,
                ..options(&common)
            };
            (import_tum(&common.input, &common.out, &o)?, common.out)
        }
        ImportCommand::Isdf { common, config } => (
            import_isdf(
                &common.input,
                config.as_deref(),
                &common.out,
                &options(&common),
            )?,
            common.out,
        ),
    };
    report(&summary, &out);
    Ok(())
}

/// Runs `usanet export`.
pub fn run_export(args: ExportArgs) -> anyhow::Result<()> {
    let reader = DatasetReader::open(&args.dataset)?;
    match args.format {
        ExportFormat::R3d => export_r3d(&reader, &args.out)?,
        ExportFormat::Tum => export_tum(&reader, &args.out)?,
        ExportFormat::Isdf => export_isdf(&reader, &args.out)?,
    }
    eprintln!("wrote {} frames to {}", reader.len(), args.out.display());
    Ok(())
}
