//! `usanet bench render` and `usanet bias`: the sensor module's commands.

use std::path::PathBuf;
use std::sync::Arc;
use std::time::Instant;

use anyhow::{Context, bail};
use clap::{Args, Subcommand};
use usanet::sensor::{
    AnchorPose, BvhLayout, BvhQuality, Camera, RayCasterConfig, RenderConfig, Renderer,
};

/// `usanet bench ...`: performance measurements printed as JSON.
#[derive(Subcommand)]
pub enum BenchCommand {
    /// Primary-ray throughput of the renderer on a scene and a pose file (the Embree anchor's
    /// workload: one ray per pixel centre, first hit only).
    Render(BenchRenderArgs),
    /// The house distribution: a vector env with a house per env against one scene, the cost
    /// of a house switch (generate + build) and its amortised share, memory per house.
    Houses(crate::houses_cmd::BenchHousesArgs),
    /// The mapping agent (`rollout --policy mapping`): wall time per env step with the online
    /// map's training, classification and planning, on a fixed number of threads.
    Mapping(crate::bench_mapping_cmd::BenchMappingArgs),
}

/// Arguments of `usanet bench render`.
#[derive(Args)]
pub struct BenchRenderArgs {
    /// Scene file (glTF/GLB).
    scene: PathBuf,
    /// Pose file: the anchor's `scene.json` (`camera.poses`, in the scene file's own frame).
    #[arg(long)]
    poses: PathBuf,
    /// Image width (pixels); intrinsics fx = fy = W/2, cx = W/2, cy = H/2.
    #[arg(long, default_value_t = 160)]
    width: u32,
    /// Image height (pixels).
    #[arg(long, default_value_t = 120)]
    height: u32,
    /// Worker threads (default: all cores).
    #[arg(long)]
    threads: Option<usize>,
    /// Timed sweeps over all poses (median reported), after one warm-up sweep.
    #[arg(long, default_value_t = 5)]
    reps: usize,
    /// BVH layout.
    #[arg(long, value_enum, default_value = "bvh2")]
    layout: LayoutArg,
    /// BVH build effort.
    #[arg(long, value_enum, default_value = "medium")]
    quality: QualityArg,
    /// Also write every ray's hit (little-endian `f32 t, u32 instance_id, u32 mesh_triangle`,
    /// poses x rows x columns; misses `0, 0, u32::MAX`) to this file, for
    /// `benches/embree_agreement.py`.
    #[arg(long)]
    dump: Option<PathBuf>,
    /// Print JSON (the only output format; kept for the documented command line).
    #[arg(long)]
    json: bool,
}

#[derive(Clone, Copy, clap::ValueEnum)]
enum LayoutArg {
    Cwbvh,
    Bvh2,
}

#[derive(Clone, Copy, clap::ValueEnum)]
enum QualityArg {
    Fast,
    Medium,
    High,
}

/// Runs `usanet bench ...`.
pub fn run_bench(cmd: BenchCommand) -> anyhow::Result<()> {
    match cmd {
        BenchCommand::Render(args) => bench_render(args),
        BenchCommand::Houses(args) => crate::houses_cmd::bench(args),
        BenchCommand::Mapping(args) => crate::bench_mapping_cmd::bench(args),
    }
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

fn bench_render(args: BenchRenderArgs) -> anyhow::Result<()> {
    let _ = args.json;
    if args.reps == 0 {
        bail!("--reps must be >= 1");
    }
    let threads = args.threads.unwrap_or_else(rayon::current_num_threads);
    if threads == 0 {
        bail!("--threads must be >= 1");
    }
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()?;
    // The loader converts the Y-up glTF file to usanet's Z-up frame; map the poses the same way.
    let world_from_file = usanet::math::z_up_from_y_up();
    let t_load = Instant::now();
    let scene = Arc::new(usanet::scene::load_scene(&args.scene, None)?);
    let load_s = t_load.elapsed().as_secs_f64();
    let poses = AnchorPose::load_all(&args.poses)?;
    let intr = AnchorPose::intrinsics(args.width, args.height)?;
    let cameras: Vec<Camera> = poses
        .iter()
        .map(|p| p.camera(intr, &world_from_file))
        .collect::<Result<_, _>>()?;
    let config = RenderConfig {
        caster: RayCasterConfig {
            layout: match args.layout {
                LayoutArg::Cwbvh => BvhLayout::Cwbvh,
                LayoutArg::Bvh2 => BvhLayout::Bvh2,
            },
            quality: match args.quality {
                QualityArg::Fast => BvhQuality::Fast,
                QualityArg::Medium => BvhQuality::Medium,
                QualityArg::High => BvhQuality::High,
            },
        },
        ..RenderConfig::default()
    };
    // BVH build: median of 3 builds.
    let mut builds = Vec::new();
    let mut renderer = None;
    for _ in 0..3 {
        let t = Instant::now();
        let r = pool.install(|| Renderer::with_config(scene.clone(), config));
        builds.push(t.elapsed().as_secs_f64());
        renderer = Some(r);
    }
    let renderer = renderer.context("no build")?;
    let n = intr.pixel_count();
    let mut hits_buf = vec![vec![(0.0f32, 0u32); n]; cameras.len()];
    let sweep = |out: &mut [Vec<(f32, u32)>]| {
        let t = Instant::now();
        // Frames in parallel too (each frame's tiles are parallel inside), so that threads
        // do not meet at a barrier after every frame; the Embree harness likewise hands
        // whole frames to its threads.
        pool.install(|| {
            use rayon::prelude::*;
            cameras
                .par_iter()
                .zip(out.par_iter_mut())
                .for_each(|(cam, o)| renderer.render_depth_into(cam, o));
        });
        t.elapsed().as_secs_f64()
    };
    sweep(&mut hits_buf);
    let times: Vec<f64> = (0..args.reps).map(|_| sweep(&mut hits_buf)).collect();
    let depth: Vec<Vec<f32>> = hits_buf
        .iter()
        .map(|f| f.iter().map(|h| h.0).collect())
        .collect();
    let sweep_s = median(times.clone());
    let rays = (cameras.len() * n) as f64;
    let hits = depth.iter().flatten().filter(|&&d| d > 0.0).count();
    let depth_sum: f64 = depth.iter().flatten().map(|&d| f64::from(d)).sum();
    // Full frames (depth + RGB + ids), for reference.
    let full_times: Vec<f64> = (0..args.reps.min(3))
        .map(|_| {
            let t = Instant::now();
            pool.install(|| {
                use rayon::prelude::*;
                cameras.par_iter().for_each(|cam| {
                    std::hint::black_box(renderer.render(cam));
                });
            });
            t.elapsed().as_secs_f64()
        })
        .collect();
    let full_s = median(full_times);
    if let Some(path) = &args.dump {
        let mut bytes = Vec::with_capacity(cameras.len() * n * 12);
        for cam in &cameras {
            let dirs: Vec<_> = (0..intr.height)
                .flat_map(|v| (0..intr.width).map(move |u| (u, v)))
                .map(|(u, v)| cam.pixel_direction(u, v))
                .collect();
            let mut hits = vec![None; dirs.len()];
            pool.install(|| {
                renderer
                    .caster()
                    .cast_from_origin(cam.position(), &dirs, &mut hits)
            });
            for h in hits {
                let (t, id, tri) = h.map_or((0.0f32, 0u32, u32::MAX), |h| {
                    (h.t, h.instance_id, h.mesh_triangle)
                });
                bytes.extend_from_slice(&t.to_le_bytes());
                bytes.extend_from_slice(&id.to_le_bytes());
                bytes.extend_from_slice(&tri.to_le_bytes());
            }
        }
        usanet::store::write_file(path, &bytes)
            .with_context(|| format!("writing {}", path.display()))?;
    }
    let out = serde_json::json!({
        "scene": args.scene,
        "triangles": scene.triangle_count(),
        "objects": scene.objects.len(),
        "poses": cameras.len(),
        "width": args.width,
        "height": args.height,
        "threads": threads,
        "layout": format!("{:?}", config.caster.layout).to_lowercase(),
        "quality": format!("{:?}", config.caster.quality).to_lowercase(),
        "reps": args.reps,
        "rays_per_s": rays / sweep_s,
        "ms_per_frame": 1e3 * sweep_s / cameras.len() as f64,
        "sweep_s": times,
        "bvh_build_s": median(builds.clone()),
        "bvh_build_runs_s": builds,
        "scene_load_s": load_s,
        "hit_fraction": hits as f64 / rays,
        "mean_depth_m": depth_sum / hits.max(1) as f64,
        "full_render_rays_per_s": rays / full_s,
        "full_render_ms_per_frame": 1e3 * full_s / cameras.len() as f64,
    });
    println!("{out}");
    Ok(())
}

/// Arguments of `usanet bias`.
#[derive(Args)]
pub struct BiasArgs {
    /// Point noise sigma_C (metres), per axis.
    #[arg(long, default_value_t = 0.01)]
    sigma_c: f64,
    /// True distance d from the query point to the points' centre (metres).
    #[arg(long, default_value_t = 1.0)]
    distance: f64,
    /// Largest number of aggregated points N on the curve.
    #[arg(long, default_value_t = 10000)]
    max_points: u64,
    /// Output folder (created): `bias.csv`, `bias.png`.
    #[arg(long)]
    out: PathBuf,
    /// Monte Carlo trials per decade N (0 = no Monte Carlo check).
    #[arg(long, default_value_t = 300)]
    mc_trials: u32,
    /// Monte Carlo seed.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Also print the estimator's correction for this noise preset
    /// (`none`, `realsense`, `realsense_bad_pose`)...
    #[arg(long)]
    noise: Option<String>,
    /// ... at this typical depth (metres) ...
    #[arg(long, default_value_t = 2.0)]
    depth: f64,
    /// ... and this fused point density (points per square metre of surface).
    #[arg(long, default_value_t = 10000.0)]
    points_per_m2: f64,
}

/// Runs `usanet bias`: the SDF-bias curve (CSV + PNG) and optionally the estimator.
pub fn run_bias(args: BiasArgs) -> anyhow::Result<()> {
    use usanet::sensor::{
        LinePlot, NoiseConfig, SdfBias, Series, expected_nearest_distance, log_spaced_counts,
        monte_carlo_nearest_distance,
    };
    if args.max_points == 0 {
        bail!("--max-points must be >= 1");
    }
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("creating {}", args.out.display()))?;
    let ns = log_spaced_counts(args.max_points, 20.0);
    let mut csv =
        String::from("n_points,expected_nearest_m,expected_bias_m,mc_nearest_m,mc_stderr_m\n");
    let mut curve = Vec::new();
    let mut mc_points = Vec::new();
    let mut max_z = 0.0f64;
    for &n in &ns {
        let e = expected_nearest_distance(args.sigma_c, args.distance, n)?;
        let is_decade = (n as f64).log10().fract() == 0.0 || n == args.max_points;
        let (mc, se) = if args.mc_trials > 0 && is_decade {
            let (m, s) = monte_carlo_nearest_distance(
                args.sigma_c,
                args.distance,
                n,
                args.mc_trials,
                args.seed ^ n,
            );
            mc_points.push((n as f64, args.distance - m));
            max_z = max_z.max((m - e).abs() / s.max(1e-300));
            (format!("{m}"), format!("{s}"))
        } else {
            (String::new(), String::new())
        };
        csv.push_str(&format!("{n},{e},{},{mc},{se}\n", args.distance - e));
        curve.push((n as f64, args.distance - e));
    }
    let csv_path = args.out.join("bias.csv");
    usanet::store::write_file(&csv_path, csv.as_bytes())
        .with_context(|| format!("writing {}", csv_path.display()))?;
    let png_path = args.out.join("bias.png");
    LinePlot {
        width: 720,
        height: 480,
        series: vec![
            Series {
                points: curve,
                rgb: [30, 90, 200],
                line: true,
            },
            Series {
                points: mc_points,
                rgb: [220, 40, 40],
                line: false,
            },
        ],
    }
    .save_png(&png_path)?;
    let mut out = serde_json::json!({
        "csv": csv_path,
        "png": png_path,
        "sigma_c_m": args.sigma_c,
        "distance_m": args.distance,
        "bias_at_max_points_m": args.distance - expected_nearest_distance(args.sigma_c, args.distance, args.max_points)?,
        "mc_max_abs_z": max_z,
    });
    if let Some(name) = &args.noise {
        let cfg = NoiseConfig::preset(name)?;
        let est = SdfBias::from_noise(&cfg, args.depth, args.points_per_m2)?;
        out["estimator"] = serde_json::json!({
            "noise": name,
            "sigma_d_m": est.sigma_d_m,
            "sigma_p_m": est.sigma_p_m,
            "sigma_c_m": est.sigma_c_m,
            "points": est.points,
            "correction_m": est.correction_m(args.distance)?,
        });
    }
    println!("{out}");
    Ok(())
}
