//! `usanet goal SCENE TEXT...`: what goal texts mean in a scene (the resolver every interface
//! uses), and `--queries FILE`: how many queries of a file resolve to their labels.

use std::path::PathBuf;

use anyhow::Context;
use clap::Args;
use usanet::eval::{ResolutionReport, evaluate_resolution, parse_queries};
use usanet::language::{GoalResolver, LanguageError, ResolverConfig, nearest, scene_candidates};
use usanet::scene::load_scene;

use crate::map_cmd::{Encoder, encoder};

/// Resolve goal texts against a scene's objects, or measure a queries file.
#[derive(Args, Debug)]
pub struct GoalArgs {
    /// The scene (any format `usanet scene` reads).
    scene: PathBuf,
    /// Goal texts to resolve.
    #[arg(value_name = "TEXT", required_unless_present = "queries")]
    texts: Vec<String>,
    /// Scene name inside a dataset.
    #[arg(long)]
    name: Option<String>,
    /// Measure this queries file (JSON lines with `labels`; lines whose labels the scene
    /// lacks are skipped): accuracy overall and per `kind`.
    #[arg(long, value_name = "FILE")]
    queries: Option<PathBuf>,
    /// Resolve without the affordance lexicon.
    #[arg(long)]
    no_lexicon: bool,
    /// A resolver config (JSON, `ResolverConfig`) instead of the defaults.
    #[arg(long, value_name = "FILE")]
    config: Option<PathBuf>,
    /// Print JSON.
    #[arg(long)]
    json: bool,
    /// Print the queries that did not resolve to their labels (with --queries).
    #[arg(long)]
    failures: bool,
    /// With --queries: write every query's per-label score features (JSON) to this file, for
    /// tuning the resolver's weights offline.
    #[arg(long, value_name = "FILE")]
    features: Option<PathBuf>,
    /// Text encoder.
    #[arg(long, value_enum, default_value_t = Encoder::Minilm)]
    encoder: Encoder,
}

pub fn run(args: GoalArgs) -> anyhow::Result<()> {
    let scene = load_scene(&args.scene, args.name.as_deref())
        .with_context(|| format!("loading the scene {}", args.scene.display()))?;
    let mut config = match &args.config {
        Some(path) => {
            let text = std::fs::read_to_string(path)
                .with_context(|| format!("reading {}", path.display()))?;
            serde_json::from_str::<ResolverConfig>(&text)
                .with_context(|| format!("{}: expected a resolver config", path.display()))?
        }
        None => ResolverConfig::default(),
    };
    if args.no_lexicon {
        config.lexicon = false;
    }
    let encoder = encoder(args.encoder)?;
    let resolver = GoalResolver::new(&scene_candidates(&scene), encoder.as_ref(), config)?;
    if let Some(path) = &args.queries {
        let text =
            std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
        let queries: Vec<_> = parse_queries(&text, path)?
            .into_iter()
            .map(|q| q.spec)
            .collect();
        let report = evaluate_resolution(&resolver, encoder.as_ref(), &queries)?;
        if let Some(out) = &args.features {
            let mut rows = Vec::new();
            for q in &queries {
                let embedding = encoder.embed(&q.text)?;
                rows.push(serde_json::json!({
                    "text": q.text,
                    "kind": q.kind,
                    "labels": q.labels,
                    "features": resolver.features(&q.text, &embedding),
                }));
            }
            usanet::store::write_file(out, serde_json::to_string(&rows)?.as_bytes())?;
        }
        print_report(&report, &args)?;
        return Ok(());
    }
    let mut out = Vec::new();
    for text in &args.texts {
        let embedding = encoder.embed(text)?;
        let ranking = resolver.rank_embedded(text, &embedding);
        let resolved = resolver.resolve_embedded(text, &embedding);
        if let Err(e @ LanguageError::EmptyGoal) = resolved {
            return Err(e.into());
        }
        if args.json {
            out.push(serde_json::json!({
                "text": text,
                "labels": resolved.as_ref().map(|r| r.labels.clone()).unwrap_or_default(),
                "error": resolved.as_ref().err().map(ToString::to_string),
                "ranking": ranking.iter().take(5).collect::<Vec<_>>(),
            }));
        } else {
            match resolved {
                Ok(r) => println!(
                    "{text:?} -> {} ({})",
                    r.labels.join(" | "),
                    nearest(&ranking, 3)
                ),
                Err(e) => println!("{text:?} -> no match: {e}"),
            }
        }
    }
    if args.json {
        println!("{}", serde_json::to_string_pretty(&out)?);
    }
    Ok(())
}

fn print_report(report: &ResolutionReport, args: &GoalArgs) -> anyhow::Result<()> {
    if args.json {
        println!("{}", serde_json::to_string_pretty(report)?);
        return Ok(());
    }
    let line = |name: &str, c: &usanet::eval::ResolutionCounts| {
        println!(
            "{name:<14} {:>4} queries  {:>5.3} correct  {:>3} wrong  {:>3} unmatched",
            c.queries,
            c.accuracy(),
            c.wrong,
            c.unmatched
        );
    };
    line("all", &report.all);
    for (kind, c) in &report.by_kind {
        line(kind, c);
    }
    if report.skipped > 0 {
        println!(
            "({} queries skipped: none of their labels is in the scene)",
            report.skipped
        );
    }
    if args.failures {
        for r in report.records.iter().filter(|r| !r.correct) {
            println!(
                "  {:?} [{}] -> [{}]  ({})",
                r.text,
                r.truth.join(", "),
                r.resolved.join(", "),
                r.nearest
            );
        }
    }
    Ok(())
}
