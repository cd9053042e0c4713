//! The report writer: lays a [`DemoReport`] out as sections (text, tables, pictures) and
//! renders them as `report.md` and `report.html`, next to `report.json`; every file is written
//! to a temporary name and renamed into place.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use super::{DemoError, DemoReport, StageStatus};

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

fn skipped_text(report: &DemoReport, stage: &str) -> Block {
    Block::Text(match report.stage(stage).map(|s| &s.status) {
        Some(StageStatus::Failed { reason }) => format!("failed: {reason}"),
        Some(StageStatus::Skipped { reason }) => format!("skipped: {reason}"),
        Some(s) => format!("{}: no result recorded", s.word()),
        None => "not run".into(),
    })
}

/// The report as sections (shared by the Markdown and HTML renderings).
fn sections(r: &DemoReport) -> Vec<Section> {
    let mut out = Vec::new();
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
        let line = |key: &str, what: &str| {
            ro.get(key).map(|v| {
                let num = |k: &str| {
                    v.get(k)
                        .and_then(serde_json::Value::as_f64)
                        .map(|x| f(x, 2))
                        .unwrap_or_else(|| "n/a".into())
                };
                format!(
                    "{what}: success {}, SPL {}, episodes with a contact {}",
                    num("success"),
                    num("spl"),
                    num("contact_episode_rate")
                )
            })
        };
        let parts: Vec<String> = [
            line("map", "planning on the USA-Net map"),
            line("oracle", "on the exact scene (oracle)"),
        ]
        .into_iter()
        .flatten()
        .collect();
        if !parts.is_empty() {
            summary.push(format!("Expert rollout {}.", parts.join("; ")));
        }
    }
    out.push(Section {
        title: "Summary".into(),
        blocks: summary.into_iter().map(Block::Text).collect(),
    });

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
                s.name.clone(),
                s.status.word().into(),
                f(s.seconds, 1),
                notes,
            ]
        })
        .collect();
    out.push(Section {
        title: "Stages".into(),
        blocks: vec![Block::Table(
            ["#", "stage", "status", "time (s)", "notes"]
                .map(String::from)
                .to_vec(),
            rows,
        )],
    });

    let capture = match &r.capture {
        Some(c) => vec![Block::Text(format!(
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
        ))],
        None => vec![skipped_text(r, "capture")],
    };
    out.push(Section {
        title: "Capture".into(),
        blocks: capture,
    });

    let bias = match &r.bias {
        Some(b) => vec![Block::Text(format!(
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
        ))],
        None => vec![skipped_text(r, "bias curve")],
    };
    out.push(Section {
        title: "SDF bias".into(),
        blocks: bias,
    });

    let training = match &r.training {
        Some(t) => vec![Block::Text(format!(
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
        ))],
        None => vec![skipped_text(r, "train map")],
    };
    out.push(Section {
        title: "Map training".into(),
        blocks: training,
    });

    let eval = match &r.map_eval {
        Some(e) => vec![
            Block::Text("The trained map against the exact scene (`usanet map eval`).".into()),
            Block::Table(
                ["metric", "value", "what it measures"]
                    .map(String::from)
                    .to_vec(),
                vec![
                    vec![
                        "sdf_mae_m".into(),
                        f(f64::from(e.sdf_mae_m), 4),
                        "mean SDF error within 2 m of surfaces, metres".into(),
                    ],
                    vec![
                        "sdf_mae_near_m".into(),
                        f(f64::from(e.sdf_mae_near_m), 4),
                        "the same within 0.3 m".into(),
                    ],
                    vec![
                        "nav_iou".into(),
                        f(f64::from(e.nav_iou), 3),
                        "navigable-area IoU, bias correction on".into(),
                    ],
                    vec![
                        "nav_iou_uncorrected".into(),
                        e.nav_iou_uncorrected
                            .map_or_else(|| "not measured".to_string(), |v| f(f64::from(v), 3)),
                        "the same for a map trained without the bias correction".into(),
                    ],
                    vec![
                        "semantic_top1".into(),
                        f(f64::from(e.semantic_top1), 3),
                        "surface points whose most similar label is right".into(),
                    ],
                    vec![
                        "label_hit_rate".into(),
                        f(f64::from(e.label_hit_rate), 3),
                        "labels whose best point is within 0.5 m of such an object".into(),
                    ],
                ],
            ),
        ],
        None => vec![skipped_text(r, "map eval")],
    };
    out.push(Section {
        title: "Map vs ground truth".into(),
        blocks: eval,
    });

    let paths = if r.paths.is_empty() {
        match r.stage("paths") {
            Some(st) if st.status.is_ok() => vec![Block::Text(if st.notes.is_empty() {
                "No query was given.".into()
            } else {
                st.notes.join("; ")
            })],
            _ => vec![skipped_text(r, "paths")],
        }
    } else {
        vec![Block::Table(
            [
                "query",
                "planner",
                "length (m)",
                "goal to label (m)",
                "success",
                "collision-free",
            ]
            .map(String::from)
            .to_vec(),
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
                        if p.success { "yes" } else { "no" }.into(),
                        if p.collision_free { "yes" } else { "no" }.into(),
                    ]
                })
                .collect(),
        )]
    };
    out.push(Section {
        title: "Paths to the queries".into(),
        blocks: paths,
    });

    out.push(Section {
        title: "Planner evaluation".into(),
        blocks: match &r.planners_markdown {
            Some(md) => vec![Block::Markdown(md.clone())],
            None => vec![skipped_text(r, "planner eval")],
        },
    });

    out.push(Section {
        title: "Expert rollout".into(),
        blocks: match &r.rollout {
            Some(v) => rollout_blocks(v),
            None => vec![skipped_text(r, "rollout")],
        },
    });

    out.push(Section {
        title: "Pictures".into(),
        blocks: if r.pictures.is_empty() {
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
        },
    });
    out
}

fn rollout_blocks(v: &serde_json::Value) -> Vec<Block> {
    let mut blocks = Vec::new();
    for (key, title) in [
        ("map", "Planning on the USA-Net map of this demo"),
        ("oracle", "Planning on the exact scene (oracle)"),
    ] {
        if let Some(one) = v.get(key) {
            blocks.push(Block::Text(format!("**{title}**")));
            blocks.extend(one_rollout_blocks(one));
        }
    }
    blocks
}

fn one_rollout_blocks(v: &serde_json::Value) -> Vec<Block> {
    let num = |v: &serde_json::Value, k: &str| {
        v.get(k)
            .and_then(serde_json::Value::as_f64)
            .map(|x| f(x, 3))
            .unwrap_or_else(|| "n/a".into())
    };
    let text = |v: &serde_json::Value, k: &str| {
        v.get(k)
            .map(|x| match x {
                serde_json::Value::String(s) => s.clone(),
                other => other.to_string(),
            })
            .unwrap_or_else(|| "n/a".into())
    };
    let mut blocks = vec![
        Block::Text(format!(
            "Env `{}`, policy {} following the {}, {} episodes (`usanet rollout`).",
            text(v, "env"),
            text(v, "policy"),
            text(v, "planner"),
            text(v, "episodes")
        )),
        Block::Table(
            ["metric", "value"].map(String::from).to_vec(),
            [
                "success",
                "spl",
                "contact_episode_rate",
                "collision_rate",
                "mean_steps",
            ]
            .iter()
            .map(|k| vec![(*k).to_string(), num(v, k)])
            .collect(),
        ),
    ];
    if let Some(rows) = v.get("rows").and_then(serde_json::Value::as_array) {
        blocks.push(Block::Table(
            ["seed", "goal", "success", "SPL", "steps", "collisions"]
                .map(String::from)
                .to_vec(),
            rows.iter()
                .map(|row| {
                    vec![
                        text(row, "seed"),
                        text(row, "goal_text"),
                        text(row, "success"),
                        num(row, "spl"),
                        text(row, "steps"),
                        text(row, "collisions"),
                    ]
                })
                .collect(),
        ));
    }
    blocks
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
                    name: "capture".into(),
                    status: StageStatus::Failed {
                        reason: "no <path> | here".into(),
                    },
                    seconds: 0.25,
                    notes: vec![],
                },
                StageRecord {
                    name: "train map".into(),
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
            planners_markdown: None,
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
            planners_markdown: Some("# Planner evaluation: x\n\n## Table I\n\n| a |\n".into()),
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
}
