//! The report writer: lays a [`DemoReport`] out as sections (text, tables, pictures) and
//! renders them as `report.md` and `report.html`, next to `report.json`; every file is written
//! to a temporary name and renamed into place.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use crate::env::RolloutReport;
use crate::eval::MapEvalReport;

use super::{
    BiasSummary, CaptureSummary, DemoError, DemoReport, PlannerEvalSummary, RolloutSummary, Stage,
    StageStatus, TrainingSummary,
};

/// Files the writer produces inside the report folder.
pub const REPORT_FILES: [&str; 3] = ["report.md", "report.html", "report.json"];

/// One block of a section.
#[derive(Clone, Debug, PartialEq)]
enum Block {
    Text(String),
    Table(Vec<String>, Vec<Vec<String>>),
    /// Preformatted Markdown from another module (the harness tables).
    Markdown(String),
    Image {
        file: String,
        title: String,
        caption: String,
    },
}

#[derive(Clone, Debug, PartialEq)]
struct Section {
    title: String,
    blocks: Vec<Block>,
}

fn f(v: f64, digits: usize) -> String {
    if v.is_finite() {
        format!("{v:.digits$}")
    } else {
        format!("{v}")
    }
}

fn skipped_text(report: &DemoReport, stage: Stage) -> Block {
    Block::Text(match report.stage(stage).map(|s| &s.status) {
        Some(StageStatus::Failed { reason }) => format!("failed: {reason}"),
        Some(StageStatus::Skipped { reason }) => format!("skipped: {reason}"),
        Some(s) => format!("{}: no result recorded", s.word()),
        None => "not run".into(),
    })
}

fn section(title: &str, blocks: Vec<Block>) -> Section {
    Section {
        title: title.into(),
        blocks,
    }
}

/// The section of an optional result: its `blocks`, else why `stage` gave none.
fn result_section(
    r: &DemoReport,
    title: &str,
    stage: Stage,
    blocks: Option<Vec<Block>>,
) -> Section {
    section(
        title,
        blocks.unwrap_or_else(|| vec![skipped_text(r, stage)]),
    )
}

fn table(head: &[&str], rows: Vec<Vec<String>>) -> Block {
    Block::Table(head.iter().map(|h| (*h).to_string()).collect(), rows)
}

/// The report as sections (shared by the Markdown and HTML renderings).
fn sections(r: &DemoReport) -> Vec<Section> {
    let planners = |p: &PlannerEvalSummary| vec![Block::Markdown(p.markdown.clone())];
    vec![
        summary_section(r),
        stages_section(r),
        result_section(
            r,
            "Capture",
            Stage::Capture,
            r.capture.as_ref().map(capture_blocks),
        ),
        result_section(
            r,
            "SDF bias",
            Stage::BiasCurve,
            r.bias.as_ref().map(bias_blocks),
        ),
        result_section(
            r,
            "Map training",
            Stage::TrainMap,
            r.training.as_ref().map(training_blocks),
        ),
        result_section(
            r,
            "Map vs ground truth",
            Stage::MapEval,
            r.map_eval.as_ref().map(map_eval_blocks),
        ),
        paths_section(r),
        result_section(
            r,
            "Planner evaluation",
            Stage::PlannerEval,
            r.planners.as_ref().map(planners),
        ),
        result_section(
            r,
            "Expert rollout",
            Stage::Rollout,
            r.rollout.as_ref().map(rollout_blocks),
        ),
        pictures_section(r),
    ]
}

fn rollout_line(what: &str, ro: &RolloutReport) -> String {
    format!(
        "{what}: success {}, SPL {}, episodes with a contact {}",
        f(ro.success, 2),
        f(ro.spl, 2),
        f(ro.contact_episode_rate, 2)
    )
}

fn summary_section(r: &DemoReport) -> Section {
    let mut summary = vec![];
    if let Some(s) = &r.scene {
        summary.push(format!(
            "Scene `{}`{}: {} objects, {} triangles, {} labels.",
            s.source,
            s.name
                .as_ref()
                .map(|n| format!(" (scene `{n}`)"))
                .unwrap_or_default(),
            s.objects,
            s.triangles,
            s.labels.len()
        ));
    }
    if let Some(e) = &r.encoder {
        summary.push(format!(
            "Text encoder: {} ({} dimensions){}{}.",
            e.kind,
            e.dim,
            if e.fetched {
                ", fetched during this run"
            } else {
                ""
            },
            e.fallback_reason
                .as_ref()
                .map(|why| format!("; **fallback** because MiniLM could not be used: {why}"))
                .unwrap_or_default()
        ));
    }
    summary.push(format!(
        "Profile `{}`, total {} s on {} threads, usanet {}; cache `{}`{}.",
        r.profile,
        f(r.total_seconds, 1),
        r.threads,
        r.usanet_version,
        r.cache.dir,
        if r.cache.reuse { "" } else { " (not reused)" }
    ));
    if let Some(ro) = &r.rollout {
        let parts: Vec<String> = ro
            .map
            .iter()
            .map(|m| rollout_line("planning on the USA-Net map", m))
            .chain([rollout_line("on the exact scene (oracle)", &ro.oracle)])
            .collect();
        summary.push(format!("Expert rollout {}.", parts.join("; ")));
    }
    section("Summary", summary.into_iter().map(Block::Text).collect())
}

fn stages_section(r: &DemoReport) -> Section {
    let rows = r
        .stages
        .iter()
        .enumerate()
        .map(|(i, s)| {
            let mut notes = s.notes.join("; ");
            if let Some(reason) = s.status.reason() {
                notes = if notes.is_empty() {
                    reason.to_string()
                } else {
                    format!("{reason}; {notes}")
                };
            }
            vec![
                (i + 1).to_string(),
                s.name.name().into(),
                s.status.word().into(),
                f(s.seconds, 1),
                notes,
            ]
        })
        .collect();
    section(
        "Stages",
        vec![table(&["#", "stage", "status", "time (s)", "notes"], rows)],
    )
}

fn capture_blocks(c: &CaptureSummary) -> Vec<Block> {
    vec![Block::Text(format!(
        "{} frames of {}x{} RGB-D + instance ids along a collision-free scan, {} valid \
         points; depth noise sigma {} m + {} m^-1 z^2, pose noise {} m / {} deg{}. Dataset: `{}`.",
        c.frames,
        c.width,
        c.height,
        c.points,
        c.noise.depth.sigma0_m,
        c.noise.depth.k_per_m,
        c.noise.pose.translation_sigma_m,
        c.noise.pose.rotation_sigma_deg,
        if c.cached { " (from the cache)" } else { "" },
        c.dir
    ))]
}

fn bias_blocks(b: &BiasSummary) -> Vec<Block> {
    vec![Block::Text(format!(
        "Noise sigma_C = {} m (depth {} m, pose {} m). A point {} m from a surface \
         observed by {} noisy points gets an SDF underestimated by {} m on average: the \
         correction the map's targets receive. The curve (`bias.png`) shows the expected \
         underestimate against the number of points.",
        f(b.sigma_c_m, 4),
        f(b.sigma_d_m, 4),
        f(b.sigma_p_m, 4),
        b.distance_m,
        b.points,
        f(b.correction_m, 4)
    ))]
}

fn training_blocks(t: &TrainingSummary) -> Vec<Block> {
    vec![Block::Text(format!(
        "Network {}, {} steps{}{}; final loss {}. Checkpoint: `{}`.",
        t.network,
        t.steps,
        if t.cached {
            " (from the cache)".to_string()
        } else {
            format!(" in {} s", f(t.seconds, 1))
        },
        t.steps_per_s
            .map(|s| format!(" ({} steps/s)", f(s, 2)))
            .unwrap_or_default(),
        t.final_loss
            .map(|l| f(f64::from(l), 4))
            .unwrap_or_else(|| "n/a".into()),
        t.dir
    ))]
}

fn map_eval_blocks(e: &MapEvalReport) -> Vec<Block> {
    let row = |name: &str, value: String, what: &str| vec![name.into(), value, what.into()];
    vec![
        Block::Text("The trained map against the exact scene (`usanet map eval`).".into()),
        table(
            &["metric", "value", "what it measures"],
            vec![
                row(
                    "sdf_mae_m",
                    f(f64::from(e.sdf_mae_m), 4),
                    "mean SDF error within 2 m of surfaces, metres",
                ),
                row(
                    "sdf_mae_near_m",
                    f(f64::from(e.sdf_mae_near_m), 4),
                    "the same within 0.3 m",
                ),
                row(
                    "nav_iou",
                    f(f64::from(e.nav_iou), 3),
                    "navigable-area IoU, bias correction on",
                ),
                row(
                    "nav_iou_planner",
                    e.nav_iou_planner
                        .map_or_else(|| "not measured".to_string(), |v| f(f64::from(v), 3)),
                    "the same for the planner's grid over the map (SDF and observed space)",
                ),
                row(
                    "nav_iou_uncorrected",
                    e.nav_iou_uncorrected
                        .map_or_else(|| "not measured".to_string(), |v| f(f64::from(v), 3)),
                    "the same for a map trained without the bias correction",
                ),
                row(
                    "semantic_top1",
                    f(f64::from(e.semantic_top1), 3),
                    "surface points whose most similar label is right",
                ),
                row(
                    "label_hit_rate",
                    f(f64::from(e.label_hit_rate), 3),
                    "labels whose best point is within 0.5 m of such an object",
                ),
            ],
        ),
    ]
}

fn paths_section(r: &DemoReport) -> Section {
    let blocks = if r.paths.is_empty() {
        match r.stage(Stage::Paths) {
            Some(st) if st.status.is_ok() => vec![Block::Text(if st.notes.is_empty() {
                "No query was given.".into()
            } else {
                st.notes.join("; ")
            })],
            _ => vec![skipped_text(r, Stage::Paths)],
        }
    } else {
        let yes_no = |b: bool| if b { "yes" } else { "no" }.to_string();
        vec![table(
            &[
                "query",
                "planner",
                "length (m)",
                "goal to label (m)",
                "success",
                "collision-free",
            ],
            r.paths
                .iter()
                .map(|p| {
                    vec![
                        p.query.clone(),
                        p.planner.clone(),
                        f(f64::from(p.length_m), 2),
                        p.goal_to_label_m
                            .map(|d| f(f64::from(d), 2))
                            .unwrap_or_else(|| "n/a".into()),
                        yes_no(p.success),
                        yes_no(p.collision_free),
                    ]
                })
                .collect(),
        )]
    };
    section("Paths to the queries", blocks)
}

fn pictures_section(r: &DemoReport) -> Section {
    let blocks = if r.pictures.is_empty() {
        vec![Block::Text("No pictures were written.".into())]
    } else {
        r.pictures
            .iter()
            .map(|p| Block::Image {
                file: p.file.clone(),
                title: p.title.clone(),
                caption: p.caption.clone(),
            })
            .collect()
    };
    section("Pictures", blocks)
}

fn rollout_blocks(ro: &RolloutSummary) -> Vec<Block> {
    let mut blocks = Vec::new();
    if let Some(m) = &ro.map {
        blocks.push(Block::Text(
            "**Planning on the USA-Net map of this demo**".into(),
        ));
        blocks.extend(one_rollout_blocks(m));
    }
    blocks.push(Block::Text(
        "**Planning on the exact scene (oracle)**".into(),
    ));
    blocks.extend(one_rollout_blocks(&ro.oracle));
    blocks
}

fn one_rollout_blocks(v: &RolloutReport) -> Vec<Block> {
    vec![
        Block::Text(format!(
            "Env `{}`, policy {} following the {}, {} episodes (`usanet rollout`).",
            v.env, v.policy, v.planner, v.episodes
        )),
        table(
            &["metric", "value"],
            [
                ("success", v.success),
                ("spl", v.spl),
                ("contact_episode_rate", v.contact_episode_rate),
                ("collision_rate", v.collision_rate),
                ("mean_steps", v.mean_steps),
            ]
            .iter()
            .map(|(k, x)| vec![(*k).to_string(), f(*x, 3)])
            .collect(),
        ),
        table(
            &["seed", "goal", "success", "SPL", "steps", "collisions"],
            v.rows
                .iter()
                .map(|row| {
                    vec![
                        row.seed.to_string(),
                        row.goal_text.clone(),
                        row.success.to_string(),
                        f(row.spl, 3),
                        row.steps.to_string(),
                        row.collisions.to_string(),
                    ]
                })
                .collect(),
        ),
    ]
}

fn md_cell(s: &str) -> String {
    s.replace('|', "\\|").replace('\n', " ")
}

/// The report as Markdown.
pub fn render_markdown(report: &DemoReport) -> String {
    let mut s = String::from("# usanet demo report\n");
    for sec in sections(report) {
        let _ = write!(s, "\n## {}\n\n", sec.title);
        for b in sec.blocks {
            match b {
                Block::Text(t) => {
                    let _ = writeln!(s, "{t}\n");
                }
                Block::Markdown(m) => {
                    // Another module's document: its headings go below this section's.
                    for line in m.trim_end().lines() {
                        if line.starts_with('#') {
                            let _ = writeln!(s, "##{line}");
                        } else {
                            let _ = writeln!(s, "{line}");
                        }
                    }
                    s.push('\n');
                }
                Block::Table(head, rows) => {
                    let _ = writeln!(s, "| {} |", head.join(" | "));
                    let _ = writeln!(s, "|{}", "---|".repeat(head.len()));
                    for row in rows {
                        let cells: Vec<String> = row.iter().map(|c| md_cell(c)).collect();
                        let _ = writeln!(s, "| {} |", cells.join(" | "));
                    }
                    s.push('\n');
                }
                Block::Image {
                    file,
                    title,
                    caption,
                } => {
                    let _ = writeln!(s, "### {title}\n\n![{title}]({file})\n\n{caption}\n");
                }
            }
        }
    }
    s
}

fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// Inline Markdown `code` and **bold** to HTML (after escaping).
fn inline(s: &str) -> String {
    let mut out = String::new();
    for (i, part) in esc(s).split('`').enumerate() {
        if i % 2 == 1 {
            let _ = write!(out, "<code>{part}</code>");
        } else {
            for (j, p) in part.split("**").enumerate() {
                if j % 2 == 1 {
                    let _ = write!(out, "<strong>{p}</strong>");
                } else {
                    out.push_str(p);
                }
            }
        }
    }
    out
}

/// The report as a self-contained HTML page (pictures linked from the same folder).
pub fn render_html(report: &DemoReport) -> String {
    let mut s = String::from(
        "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n\
         <title>usanet demo report</title>\n<style>\n\
         body { font-family: sans-serif; max-width: 60em; margin: 2em auto; padding: 0 1em; }\n\
         table { border-collapse: collapse; margin: 1em 0; }\n\
         td, th { border: 1px solid #bbb; padding: 0.25em 0.6em; text-align: left; }\n\
         figure { display: inline-block; margin: 1em; vertical-align: top; max-width: 45%; }\n\
         figure img { width: 100%; image-rendering: pixelated; border: 1px solid #ccc; }\n\
         pre { background: #f4f4f4; padding: 0.6em; overflow-x: auto; }\n\
         </style>\n</head>\n<body>\n<h1>usanet demo report</h1>\n",
    );
    for sec in sections(report) {
        let id = sec.title.to_lowercase().replace(' ', "-");
        let _ = writeln!(s, "<h2 id=\"{}\">{}</h2>", esc(&id), esc(&sec.title));
        for b in sec.blocks {
            match b {
                Block::Text(t) => {
                    let _ = writeln!(s, "<p>{}</p>", inline(&t));
                }
                Block::Markdown(m) => {
                    let _ = writeln!(s, "<pre>{}</pre>", esc(m.trim_end()));
                }
                Block::Table(head, rows) => {
                    s.push_str("<table>\n<tr>");
                    for h in head {
                        let _ = write!(s, "<th>{}</th>", esc(&h));
                    }
                    s.push_str("</tr>\n");
                    for row in rows {
                        s.push_str("<tr>");
                        for c in row {
                            let _ = write!(s, "<td>{}</td>", inline(&c));
                        }
                        s.push_str("</tr>\n");
                    }
                    s.push_str("</table>\n");
                }
                Block::Image {
                    file,
                    title,
                    caption,
                } => {
                    let _ = writeln!(
                        s,
                        "<figure><img src=\"{}\" alt=\"{}\"><figcaption><strong>{}</strong>: \
                         {}</figcaption></figure>",
                        esc(&file),
                        esc(&title),
                        esc(&title),
                        inline(&caption)
                    );
                }
            }
        }
    }
    s.push_str("</body>\n</html>\n");
    s
}

/// Writes `report.md`, `report.html` and `report.json` into `dir` (created if needed), each
/// atomically. Returns the files written.
///
/// # Errors
/// [`DemoError::Io`] / [`DemoError::Json`] naming the file.
pub fn write_report(dir: &Path, report: &DemoReport) -> Result<Vec<PathBuf>, DemoError> {
    std::fs::create_dir_all(dir).map_err(DemoError::io(dir))?;
    let json_path = dir.join("report.json");
    let json = serde_json::to_string_pretty(report).map_err(|e| DemoError::Json {
        path: json_path.clone(),
        message: e.to_string(),
    })?;
    let files = [
        (dir.join("report.md"), render_markdown(report)),
        (dir.join("report.html"), render_html(report)),
        (json_path, json),
    ];
    let mut out = Vec::new();
    for (p, text) in files {
        crate::store::write_file(&p, text.as_bytes())?;
        out.push(p);
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::demo::{CacheSummary, DemoConfig, StageRecord};

    fn report() -> DemoReport {
        DemoReport {
            usanet_version: "0.1.0".into(),
            profile: "quick".into(),
            total_seconds: 1.5,
            threads: 2,
            cache: CacheSummary {
                dir: "/tmp/c".into(),
                reuse: true,
            },
            stages: vec![
                StageRecord {
                    name: Stage::Capture,
                    status: StageStatus::Failed {
                        reason: "no <path> | here".into(),
                    },
                    seconds: 0.25,
                    notes: vec![],
                },
                StageRecord {
                    name: Stage::TrainMap,
                    status: StageStatus::Skipped {
                        reason: "needs capture".into(),
                    },
                    seconds: 0.0,
                    notes: vec![],
                },
            ],
            scene: None,
            encoder: None,
            capture: None,
            bias: None,
            training: None,
            map_eval: None,
            paths: vec![],
            planners: None,
            rollout: None,
            pictures: vec![],
            config: DemoConfig::quick(),
        }
    }

    #[test]
    fn failed_and_skipped_stages_say_why_in_every_format() {
        let r = report();
        let md = render_markdown(&r);
        for title in [
            "## Stages",
            "## Capture",
            "## SDF bias",
            "## Map training",
            "## Map vs ground truth",
            "## Planner evaluation",
            "## Expert rollout",
            "## Pictures",
        ] {
            assert!(md.contains(title), "{title} missing:\n{md}");
        }
        assert!(md.contains("failed: no <path> | here"), "{md}");
        assert!(md.contains("| 1 | capture | failed | 0.2"), "{md}");
        assert!(
            md.contains("no <path> \\| here"),
            "table cells escape |: {md}"
        );
        assert!(md.contains("skipped: needs capture"), "{md}");
        let html = render_html(&r);
        assert!(html.contains("no &lt;path&gt; | here"), "{html}");
        assert!(!html.contains("<path>"));
        assert!(html.trim_end().ends_with("</html>"));
        let dir = tempfile::tempdir().unwrap();
        let files = write_report(dir.path(), &r).unwrap();
        assert_eq!(files.len(), 3);
        let back: DemoReport =
            serde_json::from_str(&std::fs::read_to_string(dir.path().join("report.json")).unwrap())
                .unwrap();
        assert_eq!(back, r);
        assert_eq!(inline("a `b` **c**"), "a <code>b</code> <strong>c</strong>");
    }

    #[test]
    fn embedded_markdown_headings_are_demoted() {
        let r = DemoReport {
            planners: Some(crate::demo::PlannerEvalSummary {
                scene: "x".into(),
                free_cells: 1,
                planners: vec![],
                free_space_closed: None,
                free_space_opened: None,
                markdown: "# Planner evaluation: x\n\n## Table I\n\n| a |\n".into(),
            }),
            ..report()
        };
        let md = render_markdown(&r);
        assert!(md.contains("\n### Planner evaluation: x\n"), "{md}");
        assert!(md.contains("\n#### Table I\n"), "{md}");
        assert_eq!(
            md.matches("\n# ").count(),
            0,
            "one top-level heading only: {md}"
        );
        assert!(render_html(&r).contains("<pre># Planner evaluation: x"));
    }

    #[test]
    fn rollouts_are_summarised_and_tabled() {
        let one = |planner: &str, success: f64| RolloutReport {
            env: "LangNav-v0".into(),
            policy: "expert".into(),
            planner: planner.into(),
            episodes: 1,
            success,
            spl: 0.5,
            soft_spl: 0.5,
            collision_rate: 0.0,
            contact_episode_rate: 0.0,
            mean_steps: 12.0,
            expert_gave_up: 0,
            map_cache: None,
            rows: vec![crate::env::EpisodeRow {
                seed: 7,
                goal_text: "go to the fridge".into(),
                success: success > 0.0,
                spl: 0.5,
                soft_spl: 0.5,
                steps: 12,
                collisions: 0,
                contacts: 0,
                start_geodesic_m: 3.0,
                path_length_m: 4.0,
                total_reward: 1.0,
                expert_gave_up: false,
                expert_error: None,
                start_pose: [0.0; 3],
                episode_id: None,
            }],
        };
        let r = DemoReport {
            rollout: Some(RolloutSummary {
                map: Some(one("grid over the map", 1.0)),
                oracle: one("grid over the exact scene", 0.0),
            }),
            ..report()
        };
        let md = render_markdown(&r);
        assert!(
            md.contains("planning on the USA-Net map: success 1.00, SPL 0.50"),
            "{md}"
        );
        assert!(
            md.contains("on the exact scene (oracle): success 0.00"),
            "{md}"
        );
        assert!(
            md.contains("| 7 | go to the fridge | true | 0.500 | 12 | 0 |"),
            "{md}"
        );
        assert!(
            md.contains("following the grid over the exact scene"),
            "{md}"
        );
        let j = serde_json::to_value(&r).unwrap();
        assert_eq!(j["rollout"]["map"]["success"], 1.0);
        assert_eq!(j["rollout"]["oracle"]["rows"][0]["seed"], 7);
    }
}
