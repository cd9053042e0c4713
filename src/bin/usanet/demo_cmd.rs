//! `usanet demo`: scene → capture → bias curve → map → evaluation → planners → rollout →
//! report (Markdown, HTML, JSON and pictures).

use std::path::PathBuf;

use anyhow::Context;
use clap::Args;
use usanet::demo::{DemoConfig, DemoOptions, StageStatus, run_demo};
use usanet::store::ArtefactStore;

/// Arguments of `usanet demo`.
#[derive(Args, Debug)]
pub struct DemoArgs {
    /// Scene (glTF/GLB, Habitat `*.scene_dataset_config.json` or `*.scene_instance.json`);
    /// default: the shipped apartment.
    #[arg(long)]
    scene: Option<PathBuf>,
    /// Scene name inside a multi-scene dataset config (e.g. `apt_0` for ReplicaCAD).
    #[arg(long)]
    scene_name: Option<String>,
    /// Report folder.
    #[arg(long, default_value = "demo-report")]
    out: PathBuf,
    /// The shortened run (about 1-2 minutes on 2 cores): smaller scan, shorter training.
    #[arg(long)]
    quick: bool,
    /// Neither reuse nor keep cached captures and maps.
    #[arg(long)]
    no_cache: bool,
    /// Artefact store folder, shared with the env's map expert [default: ~/.cache/usanet/store].
    #[arg(long)]
    cache: Option<PathBuf>,
    /// Demo config JSON (a full or partial `DemoConfig`; `--quick` is ignored with it).
    #[arg(long)]
    config: Option<PathBuf>,
    /// Training steps (overrides the config).
    #[arg(long)]
    steps: Option<usize>,
    /// Print the config that would run (JSON, a starting point for `--config`) and exit.
    #[arg(long)]
    print_config: bool,
}

/// Runs `usanet demo`.
pub fn run(args: DemoArgs) -> anyhow::Result<()> {
    let (mut config, profile) = match (&args.config, args.quick) {
        (Some(p), _) => (DemoConfig::from_file(p)?, "custom"),
        (None, true) => (DemoConfig::quick(), "quick"),
        (None, false) => (DemoConfig::default(), "default"),
    };
    if let Some(s) = args.steps {
        config.map.steps = s;
    }
    if args.print_config {
        println!("{}", serde_json::to_string_pretty(&config)?);
        return Ok(());
    }
    let cache = if args.no_cache {
        ArtefactStore::disabled()?
    } else {
        ArtefactStore::at(match args.cache {
            Some(c) => c,
            None => ArtefactStore::default_root()
                .context("no cache folder: set $HOME or $XDG_CACHE_HOME, or pass --cache DIR")?,
        })
    };
    eprintln!(
        "usanet demo ({profile}): report in {}, cache {}{}",
        args.out.display(),
        cache.root().display(),
        if cache.reuses() { "" } else { " (not reused)" }
    );
    let report = run_demo(
        &config,
        DemoOptions {
            scene: args.scene,
            scene_name: args.scene_name,
            out: args.out.clone(),
            cache,
            profile: profile.into(),
        },
        &crate::progress::Bars::new(),
    )
    .context("running the demo")?;
    let count = |f: fn(&StageStatus) -> bool| report.stages.iter().filter(|s| f(&s.status)).count();
    let ok = count(StageStatus::is_ok);
    let failed = count(|s| matches!(s, StageStatus::Failed { .. }));
    let skipped = count(|s| matches!(s, StageStatus::Skipped { .. }));
    if let Some(e) = &report.map_eval {
        println!(
            "map vs ground truth: sdf MAE {:.3} m, navigable IoU {:.3}, semantic top-1 {:.3}",
            e.sdf_mae_m, e.nav_iou, e.semantic_top1
        );
    }
    for f in ["report.md", "report.html", "report.json"] {
        println!("{}", args.out.join(f).display());
    }
    println!(
        "{ok} stages done, {failed} failed, {skipped} skipped, in {:.1} s",
        report.total_seconds
    );
    if failed > 0 {
        anyhow::bail!("{failed} stage(s) failed; the report says why");
    }
    Ok(())
}
