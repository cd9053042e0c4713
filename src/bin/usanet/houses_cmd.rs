//! `usanet bench houses` (throughput, house switch cost and memory of the house distribution)
//! and `usanet episodes houses` (fixed episode sets of a house split).

use std::path::PathBuf;
use std::time::Instant;

use anyhow::Context;
use clap::Args;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use usanet::env::{
    Action, DiscreteAction, EnvSpec, GoalSplit, HouseEpisodesConfig, HouseSplit, SceneContext,
    VecEnv, house_episode_sets,
};

/// Arguments of `usanet bench houses`.
#[derive(Args, Debug)]
pub struct BenchHousesArgs {
    /// Envs of each vector env.
    #[arg(long, default_value_t = 8)]
    envs: usize,
    /// Timed steps of each vector env (after a warm-up of 20).
    #[arg(long, default_value_t = 300)]
    steps: usize,
    /// Image width and height (pixels).
    #[arg(long, default_value_t = 128)]
    size: u32,
    /// Houses generated and built one at a time for the switch cost and the memory figure.
    #[arg(long, default_value_t = 8)]
    houses: u64,
    /// Episode length (steps) the amortised switch share is given for, besides 500.
    #[arg(long, default_value_t = 200)]
    episode_steps: u32,
}

/// Resident memory of this process, bytes (Linux; 0 elsewhere).
fn rss_bytes() -> u64 {
    std::fs::read_to_string("/proc/self/statm")
        .ok()
        .and_then(|s| s.split_whitespace().nth(1)?.parse::<u64>().ok())
        .map_or(0, |pages| pages * 4096)
}

/// Steps per second of `v` under random forward / turn actions (no stops: episodes run to
/// their step limit, as a policy's do), after 20 warm-up steps.
fn steps_per_s(v: &mut VecEnv, steps: usize) -> anyhow::Result<f64> {
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let moves = [
        DiscreteAction::MoveForward,
        DiscreteAction::TurnLeft,
        DiscreteAction::TurnRight,
    ];
    let mut act = |n: usize| -> Vec<Action> {
        (0..n)
            .map(|_| Action::Discrete(moves[rng.random_range(0..3)]))
            .collect()
    };
    for _ in 0..20 {
        v.step(&act(v.len()))?;
    }
    let t = Instant::now();
    for _ in 0..steps {
        v.step(&act(v.len()))?;
    }
    Ok((steps * v.len()) as f64 / t.elapsed().as_secs_f64())
}

/// Runs `usanet bench houses`: prints one JSON object.
pub fn bench(args: BenchHousesArgs) -> anyhow::Result<()> {
    let dir = EnvSpec::shipped_dir();
    let sized = |mut s: EnvSpec| {
        s.sensor.width = args.size;
        s.sensor.height = args.size;
        s
    };
    // The anchor: one shipped scene for every env.
    let single = sized(EnvSpec::find("LangNav-v0", &dir)?);
    let mut v = VecEnv::new(single, args.envs).context("the single-scene vector env")?;
    v.reset(Some(0))?;
    let single_sps = steps_per_s(&mut v, args.steps)?;
    drop(v);
    // A house per env.
    let houses = sized(EnvSpec::find("LangNavHouses-v0", &dir)?);
    let switch_every = houses
        .scene
        .houses
        .as_ref()
        .map_or(1, |h| h.switch_every_episodes);
    let mut v = VecEnv::new(houses.clone(), args.envs).context("the houses vector env")?;
    let t = Instant::now();
    let first = v.reset(Some(0))?;
    let first_reset_s = t.elapsed().as_secs_f64();
    let mut ids: Vec<String> = first.infos.iter().map(|i| i.scene_id.clone()).collect();
    ids.sort();
    ids.dedup();
    let houses_sps = steps_per_s(&mut v, args.steps)?;
    drop(v);
    // Switch cost, one house at a time (the work one env does when it draws a new house).
    let spec = houses.scene.houses.clone().unwrap_or_default();
    let (mut generate_s, mut build_s) = (Vec::new(), Vec::new());
    let mut kept = Vec::new();
    // One house first, so the allocator's arenas are warm before memory is measured.
    kept.push(SceneContext::from_house(
        spec.house(HouseSplit::Train, 999_999, "bench")?,
        &houses,
    )?);
    let rss_before = rss_bytes();
    for i in 0..args.houses {
        let id = spec.house(HouseSplit::Train, 1000 + i, "bench")?;
        let t = Instant::now();
        let scene = id.generate()?.to_scene();
        generate_s.push(t.elapsed().as_secs_f64());
        drop(scene);
        let t = Instant::now();
        let ctx = SceneContext::from_house(id, &houses)?;
        build_s.push(t.elapsed().as_secs_f64() - generate_s[generate_s.len() - 1]);
        kept.push(ctx);
    }
    let rss_per_house = (rss_bytes().saturating_sub(rss_before)) as f64 / args.houses as f64;
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len().max(1) as f64;
    let switch_s = mean(&generate_s) + mean(&build_s);
    // A switch stalls one env for `switch_s`; each env switches every `switch_every` episodes
    // of `len` steps: the share of the time of the steps between two switches of an env.
    let share = |len: u32| {
        let between_s = f64::from(switch_every) * f64::from(len) / houses_sps;
        switch_s / (switch_s + between_s)
    };
    let out = serde_json::json!({
        "envs": args.envs,
        "size": args.size,
        "steps": args.steps,
        "threads": rayon::current_num_threads(),
        "single_scene_steps_per_s": single_sps,
        "houses_steps_per_s": houses_sps,
        "ratio_houses_over_single": houses_sps / single_sps,
        "distinct_houses": ids.len(),
        "first_reset_s": first_reset_s,
        "generate_ms_mean": 1e3 * mean(&generate_s),
        "build_ms_mean": 1e3 * mean(&build_s),
        "switch_ms_mean": 1e3 * switch_s,
        "switch_every_episodes": switch_every,
        "switch_share_500_step_episodes": share(500),
        format!("switch_share_{}_step_episodes", args.episode_steps): share(args.episode_steps),
        "rss_bytes_per_house": rss_per_house,
    });
    drop(kept);
    println!("{}", serde_json::to_string_pretty(&out)?);
    Ok(())
}

/// Arguments of `usanet episodes houses`.
#[derive(Args, Debug)]
pub struct EpisodesHousesArgs {
    /// The house split: `val` or `test` (fixed), or `train` (the first --houses houses).
    #[arg(long)]
    split: String,
    /// Output folder: `<split>_seen.json.gz`, `<split>_synonyms.json.gz`,
    /// `<split>_unseen.json.gz` are written there (atomically).
    #[arg(long)]
    out: PathBuf,
    /// Env id of a `[scene.houses]` spec.
    #[arg(long, default_value = "LangNavHouses-v0")]
    env: String,
    /// Directory of the env specs [the shipped ones].
    #[arg(long)]
    envs_dir: Option<PathBuf>,
    /// Houses, from index 0 [every house of val/test; 100 of train].
    #[arg(long)]
    houses: Option<u64>,
    /// Episodes per house and goal split (cycling through easy, medium, hard).
    #[arg(long, default_value_t = 3)]
    per_house: usize,
    /// Seed of the draws.
    #[arg(long, default_value_t = 0)]
    seed: u64,
}

/// Runs `usanet episodes houses`.
pub fn episodes(args: EpisodesHousesArgs) -> anyhow::Result<()> {
    let dir = args.envs_dir.clone().unwrap_or_else(EnvSpec::shipped_dir);
    let mut spec = EnvSpec::find(&args.env, &dir)?;
    let split = HouseSplit::from_name(&args.split, &spec.id)?;
    // Episodes hold goal texts, not embeddings: the weight-free encoder draws the same set.
    spec.encoder = usanet::embed::EncoderConfig::Hashed(Default::default());
    let config = HouseEpisodesConfig {
        per_house: args.per_house,
        houses: args.houses,
        seed: args.seed,
        ..HouseEpisodesConfig::default()
    };
    let sets = house_episode_sets(&spec, split, &config, &crate::progress::Bars::new())?;
    for goal_split in GoalSplit::ALL {
        let Some(set) = sets.get(&goal_split) else {
            continue;
        };
        let path = args
            .out
            .join(format!("{}_{}.json.gz", split.name(), goal_split.name()));
        set.write(&path)?;
        let mut bins = std::collections::BTreeMap::<String, usize>::new();
        for e in &set.episodes {
            *bins
                .entry(e.info.difficulty.clone().unwrap_or_default())
                .or_default() += 1;
        }
        eprintln!(
            "wrote {} episodes ({} categories; {:?}) to {}",
            set.len(),
            set.category_to_task_category_id.len(),
            bins,
            path.display()
        );
    }
    Ok(())
}

/// Arguments of `usanet scene stats`.
#[derive(Args, Debug)]
pub struct StatsArgs {
    /// The house split: `train` (the first --houses houses), `val` or `test`.
    #[arg(long)]
    split: String,
    /// Output folder: `<split>.md` and `<split>_<quantity>.png` are written there.
    #[arg(long, default_value = "docs/houses")]
    out: PathBuf,
    /// Env id of a `[scene.houses]` spec.
    #[arg(long, default_value = "LangNavHouses-v0")]
    env: String,
    /// Houses, from index 0 [every house of val/test; 100 of train].
    #[arg(long)]
    houses: Option<u64>,
}

/// A histogram of `values` over bins `[lo + k w, lo + (k + 1) w)`, `bins` of them (values
/// beyond go to the last), as a PNG of bars (no text: the Markdown gives the bins).
fn histogram_png(
    values: &[f32],
    lo: f32,
    w: f32,
    bins: usize,
    path: &std::path::Path,
) -> anyhow::Result<Vec<usize>> {
    let mut counts = vec![0usize; bins];
    for &v in values {
        let k = (((v - lo) / w).floor().max(0.0) as usize).min(bins - 1);
        counts[k] += 1;
    }
    let (bar, gap, h) = (24u32, 4u32, 160u32);
    let width = bins as u32 * (bar + gap) + gap;
    let mut img = image::RgbImage::from_pixel(width, h + 8, image::Rgb([255, 255, 255]));
    let top = counts.iter().copied().max().unwrap_or(1).max(1) as f32;
    for (k, &c) in counts.iter().enumerate() {
        let bh = (c as f32 / top * h as f32).round() as u32;
        let x0 = gap + k as u32 * (bar + gap);
        for x in x0..x0 + bar {
            for y in (h + 4 - bh)..(h + 4) {
                img.put_pixel(x, y, image::Rgb(usanet::viz::heat_rgb(0.25)));
            }
        }
    }
    for x in 0..width {
        img.put_pixel(x, h + 4, image::Rgb([0, 0, 0]));
    }
    usanet::viz::save_png(&img, path)?;
    Ok(counts)
}

/// Runs `usanet scene stats`.
pub fn stats(args: StatsArgs) -> anyhow::Result<()> {
    use std::collections::BTreeMap;
    use std::fmt::Write as _;
    let spec = EnvSpec::find(&args.env, &EnvSpec::shipped_dir())?;
    let split = HouseSplit::from_name(&args.split, &spec.id)?;
    let houses = spec.scene.houses.clone().unwrap_or_default();
    let n = args
        .houses
        .or(houses.size(split))
        .unwrap_or(100)
        .min(houses.size(split).unwrap_or(u64::MAX));
    let mut rows = Vec::new();
    for i in 0..n {
        let id = houses.house(split, i, &spec.id)?;
        rows.push((id, id.generate()?.stats()));
    }
    let col = |f: &dyn Fn(&usanet::scene::generate::SceneStats) -> f32| -> Vec<f32> {
        rows.iter().map(|(_, s)| f(s)).collect()
    };
    let quantities: [(&str, Vec<f32>, f32, f32, usize); 6] = [
        ("rooms", col(&|s| s.rooms as f32), 1.0, 1.0, 10),
        ("hallways", col(&|s| s.hallways as f32), 0.0, 1.0, 2),
        ("floor_area_m2", col(&|s| s.floor_area_m2), 0.0, 20.0, 12),
        ("objects", col(&|s| s.objects as f32), 0.0, 10.0, 12),
        (
            "categories",
            col(&|s| s.categories.len() as f32),
            0.0,
            3.0,
            12,
        ),
        ("colours", col(&|s| s.colours as f32), 0.0, 5.0, 12),
    ];
    std::fs::create_dir_all(&args.out)?;
    let mut md = String::new();
    writeln!(
        md,
        "# House statistics: `{}` split ({n} houses of `{}`)\n\nWritten by `usanet scene stats --split {}`; every house generated from its seed (`usanet.generate_scene(preset, seed)`).\n",
        split.name(),
        spec.id,
        split.name()
    )?;
    let mut presets: BTreeMap<&str, usize> = BTreeMap::new();
    for (_, s) in &rows {
        *presets.entry(s.preset).or_default() += 1;
    }
    writeln!(
        md,
        "Presets: {}\n",
        presets
            .iter()
            .map(|(p, c)| format!("{p} {c}"))
            .collect::<Vec<_>>()
            .join(", ")
    )?;
    // Houses with a hallway (corridor), by preset.
    let mut halls: BTreeMap<&str, (usize, usize)> = BTreeMap::new();
    for (_, s) in &rows {
        let e = halls.entry(s.preset).or_default();
        e.0 += usize::from(s.hallways > 0);
        e.1 += 1;
    }
    let with: usize = halls.values().map(|v| v.0).sum();
    let rooms_with: Vec<usize> = rows
        .iter()
        .filter(|(_, s)| s.hallways > 0)
        .map(|(_, s)| s.rooms)
        .collect();
    writeln!(
        md,
        "Houses with a hallway (a corridor other rooms open onto; counted among the rooms): {with} of {n} ({}){}\n",
        halls
            .iter()
            .map(|(p, (w, k))| format!("{p} {w}/{k}"))
            .collect::<Vec<_>>()
            .join(", "),
        match (rooms_with.iter().min(), rooms_with.iter().max()) {
            (Some(lo), Some(hi)) => format!("; they have {lo} to {hi} rooms"),
            _ => String::new(),
        }
    )?;
    writeln!(
        md,
        "| per house | min | median | mean | max | histogram (bins) |\n|---|---|---|---|---|---|"
    )?;
    for (name, values, lo, w, bins) in &quantities {
        let mut sorted = values.clone();
        sorted.sort_by(f32::total_cmp);
        let file = format!("{}_{name}.png", split.name());
        let counts = histogram_png(values, *lo, *w, *bins, &args.out.join(&file))?;
        let mean = values.iter().sum::<f32>() / values.len().max(1) as f32;
        writeln!(
            md,
            "| {name} | {:.0} | {:.0} | {mean:.1} | {:.0} | [{file}]({file}): bins of {w} from {lo}, counts {counts:?} |",
            sorted.first().copied().unwrap_or(0.0),
            sorted.get(sorted.len() / 2).copied().unwrap_or(0.0),
            sorted.last().copied().unwrap_or(0.0),
        )?;
    }
    let mut per_category: BTreeMap<&str, usize> = BTreeMap::new();
    for (_, s) in &rows {
        for c in &s.categories {
            *per_category.entry(c.as_str()).or_default() += 1;
        }
    }
    writeln!(
        md,
        "\n## Houses holding each category\n\n| category | goal split | houses |\n|---|---|---|"
    )?;
    for (c, k) in &per_category {
        writeln!(
            md,
            "| {c} | {} | {k} |",
            usanet::env::goal_split_of(c).name()
        )?;
    }
    let path = args.out.join(format!("{}.md", split.name()));
    usanet::store::write_file(&path, md.as_bytes())?;
    eprintln!(
        "wrote {} and {} histograms",
        path.display(),
        quantities.len()
    );
    Ok(())
}
