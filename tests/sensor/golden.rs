//! Golden images: frames and env observations hashed against digests minted on `main` before the
//! renderer's fast paths (issue 14), and bit-identical results for 1 and 2 threads.
//!
//! The digests cover every channel (depth bits, RGB, instance ids, normals; the env's RGB, depth,
//! pose, reward and flags). To re-mint after a change that is *meant* to change the images, run
//! `cargo test --release --test tests -- golden --nocapture` and copy the printed digests.

use std::path::Path;
use std::sync::{Arc, OnceLock};

use sha2::{Digest, Sha256};
use usanet::embed::Embedder;
use usanet::env::{
    Action, DiscreteAction, EnvSpec, NavEnv, ResetOptions, SceneContext, VecEnv, VecStep,
    default_encoder,
};
use usanet::math::{Vec2, Vec3, Vec4};
use usanet::scene::{Material, Mesh, Scene, SceneObject, Texture, load_scene};
use usanet::sensor::{Camera, Frame, Intrinsics, RenderConfig, Renderer};

/// LangNav-v0's apartment.
fn apartment() -> Arc<Scene> {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("assets/apartment/apartment_1.scene_dataset_config.json");
    Arc::new(load_scene(&path, None).unwrap())
}

fn hex(d: Sha256) -> String {
    d.finalize().iter().map(|b| format!("{b:02x}")).collect()
}

fn hash_frame(h: &mut Sha256, f: &Frame) {
    h.update(f.width.to_le_bytes());
    h.update(f.height.to_le_bytes());
    for d in &f.depth_m {
        h.update(d.to_bits().to_le_bytes());
    }
    for c in &f.rgb {
        h.update(c);
    }
    for i in &f.instance_id {
        h.update(i.to_le_bytes());
    }
    if let Some(n) = &f.normals {
        for v in n {
            for x in v.to_array() {
                h.update(x.to_bits().to_le_bytes());
            }
        }
    }
}

/// Cameras spread over the scene's bounds at head height, several yaws and pitches.
fn cameras(scene: &Scene, intr: Intrinsics) -> Vec<Camera> {
    let (lo, hi) = scene.bounds().unwrap();
    let floor = scene.floor_z().unwrap_or(lo.z);
    let mut cams = Vec::new();
    for k in 0..8 {
        let f = (k as f32 + 0.5) / 8.0;
        let p = Vec3::new(
            lo.x + (hi.x - lo.x) * (0.2 + 0.6 * f),
            lo.y + (hi.y - lo.y) * (0.8 - 0.6 * f),
            floor + 1.2,
        );
        cams.push(Camera::from_yaw_pitch(
            intr,
            p,
            0.9 * k as f32,
            -0.35 + 0.1 * k as f32,
        ));
    }
    cams
}

fn frames_digest(renderer: &Renderer, cams: &[Camera]) -> String {
    let mut h = Sha256::new();
    for c in cams {
        hash_frame(&mut h, &renderer.render(c));
    }
    hex(h)
}

/// A quad with a texture and vertex colours in front of a plain wall, and a vertex-coloured box.
fn textured_scene() -> Arc<Scene> {
    let positions = vec![
        Vec3::new(2.0, 1.0, 1.0),
        Vec3::new(2.0, -1.0, 1.0),
        Vec3::new(2.0, -1.0, -1.0),
        Vec3::new(2.0, 1.0, -1.0),
    ];
    let mut quad = Mesh::new(positions, vec![[0, 2, 1], [0, 3, 2]]);
    quad.uvs = Some(vec![
        Vec2::new(0.0, 0.0),
        Vec2::new(2.0, 0.0),
        Vec2::new(2.0, 3.0),
        Vec2::new(0.0, 3.0),
    ]);
    quad.colors = Some(vec![
        Vec4::new(1.0, 0.5, 1.0, 1.0),
        Vec4::new(0.2, 1.0, 0.7, 1.0),
        Vec4::new(1.0, 1.0, 0.1, 1.0),
        Vec4::new(0.6, 0.6, 0.6, 1.0),
    ]);
    let rgba8 = (0..4 * 4)
        .flat_map(|i| {
            [
                (i * 37 % 256) as u8,
                (i * 91 % 256) as u8,
                (i * 13 % 256) as u8,
                255,
            ]
        })
        .collect();
    quad.material = Material {
        base_color: Vec4::new(0.9, 1.0, 0.8, 1.0),
        base_color_texture: Some(Arc::new(Texture {
            width: 4,
            height: 4,
            rgba8,
        })),
    };
    let mut wall = Mesh::new(
        vec![
            Vec3::new(4.0, 5.0, 5.0),
            Vec3::new(4.0, -5.0, 5.0),
            Vec3::new(4.0, -5.0, -5.0),
            Vec3::new(4.0, 5.0, -5.0),
        ],
        vec![[0, 2, 1], [0, 3, 2]],
    )
    .with_material(Material::from_rgb(0.7, 0.3, 0.2));
    wall.colors = None;
    let mut tri = Mesh::new(
        vec![
            Vec3::new(3.0, 2.5, -1.0),
            Vec3::new(3.0, 1.0, -1.0),
            Vec3::new(3.5, 1.5, 1.5),
        ],
        vec![[0, 1, 2]],
    )
    .with_material(Material::from_rgb(1.0, 1.0, 1.0));
    tri.colors = Some(vec![
        Vec4::new(1.0, 0.0, 0.0, 1.0),
        Vec4::new(0.0, 1.0, 0.0, 1.0),
        Vec4::new(0.0, 0.0, 1.0, 1.0),
    ]);
    let obj = |id: u32, mesh: Mesh| SceneObject {
        name: format!("o{id}"),
        label: "thing".into(),
        instance_id: id,
        meshes: vec![mesh],
        ..Default::default()
    };
    Arc::new(Scene::from_objects(vec![
        obj(1, quad),
        obj(2, wall),
        obj(3, tri),
    ]))
}

fn check(what: &str, got: &str, want: &str) {
    println!("golden {what}: {got}");
    if want == "MINT" {
        return;
    }
    assert_eq!(
        got, want,
        "{what}: the images changed (see the module docs to re-mint)"
    );
}

#[test]
fn golden_apartment_frames_are_reproduced() {
    let scene = apartment();
    let intr = Intrinsics::d435(128, 96);
    let cams = cameras(&scene, intr);
    let plain = Renderer::new(scene.clone());
    check(
        "apartment frames",
        &frames_digest(&plain, &cams),
        "26e97f3205a0cfd9fd4f48d06b7ac66fd39312e39ef621fcc7095fa355d97e20",
    );
    let normals = Renderer::with_config(
        scene,
        RenderConfig {
            with_normals: true,
            background_rgb: [10, 20, 30],
            ..Default::default()
        },
    );
    check(
        "apartment frames with normals",
        &frames_digest(&normals, &cams),
        "f05880dee6eeeb2dd2b1f16d7c2e35323148641ef1efe1fcaa99d0e0c4b6ba17",
    );
}

#[test]
fn golden_textured_frames_are_reproduced() {
    let scene = textured_scene();
    let intr = Intrinsics::new(30.0, 30.0, 33.0, 21.0, 67, 45).unwrap();
    let cams: Vec<Camera> = [(0.0f32, 0.0f32), (0.3, 0.1), (-0.4, -0.2)]
        .iter()
        .map(|&(yaw, pitch)| Camera::from_yaw_pitch(intr, Vec3::new(0.0, 0.2, 0.1), yaw, pitch))
        .collect();
    let r = Renderer::with_config(
        scene,
        RenderConfig {
            with_normals: true,
            ..Default::default()
        },
    );
    check(
        "textured frames",
        &frames_digest(&r, &cams),
        "f5dc5d932536bb9a114ebe494a3614634a44737b6da19bd610392d7a2e69fc5a",
    );
}

fn spec(noise: &str, width: u32, height: u32) -> EnvSpec {
    let mut spec = EnvSpec::find("LangNav-v0", &EnvSpec::shipped_dir()).unwrap();
    spec.sensor.noise = noise.into();
    spec.sensor.width = width;
    spec.sensor.height = height;
    spec
}

/// The apartment's context and the encoder, built once (sensor options do not enter it).
fn shared() -> &'static (Arc<SceneContext>, Arc<dyn Embedder>) {
    static SHARED: OnceLock<(Arc<SceneContext>, Arc<dyn Embedder>)> = OnceLock::new();
    SHARED.get_or_init(|| {
        let spec = spec("none", 64, 48);
        (
            SceneContext::from_spec(&spec).unwrap(),
            default_encoder().unwrap(),
        )
    })
}

fn action(k: usize) -> Action {
    Action::Discrete(match k % 7 {
        2 => DiscreteAction::TurnLeft,
        5 => DiscreteAction::TurnRight,
        _ => DiscreteAction::MoveForward,
    })
}

/// An info as the digests hash it. The digests predate the infos' `scene_id` and `split`
/// (issue 30): those are checked here and left out, so the digests still show the steps
/// unchanged.
fn info_text(info: &usanet::env::StepInfo) -> String {
    assert_eq!(
        (info.scene_id.as_str(), info.split.as_str()),
        ("apartment_1", "")
    );
    let mut info = info.clone();
    info.scene_id.clear();
    format!("{info:?}").replace(r#", scene_id: "", split: """#, "")
}

fn hash_step(h: &mut Sha256, s: &VecStep) {
    h.update(&s.rgb);
    for x in s.depth_m.iter().chain(&s.pose).chain(&s.reward) {
        h.update(x.to_bits().to_le_bytes());
    }
    for (&a, &b) in s.terminated.iter().zip(&s.truncated) {
        h.update([u8::from(a), u8::from(b)]);
    }
    for i in &s.infos {
        h.update(info_text(i).as_bytes());
    }
}

/// Digest of a fixed rollout of a `VecEnv` of `n` envs (auto-reset included: short episodes).
fn vec_rollout(noise: &str, n: usize, steps: usize) -> String {
    let mut spec = spec(noise, 64, 48);
    spec.max_episode_steps = 12;
    let (ctx, enc) = shared();
    let mut env = VecEnv::with_context(spec, ctx.clone(), enc.clone(), n);
    let mut h = Sha256::new();
    hash_step(&mut h, &env.reset(Some(7)).unwrap());
    for k in 0..steps {
        let actions: Vec<Action> = (0..n).map(|i| action(k + i)).collect();
        hash_step(&mut h, &env.step(&actions).unwrap());
    }
    hex(h)
}

/// Digest of a fixed rollout of one `NavEnv`.
fn nav_rollout(noise: &str, steps: usize) -> String {
    let (ctx, enc) = shared();
    let mut env = NavEnv::with_context(spec(noise, 128, 128), ctx.clone(), enc.clone());
    let mut h = Sha256::new();
    let (o, _) = env.reset(Some(3), &ResetOptions::default()).unwrap();
    h.update(&o.rgb);
    for k in 0..steps {
        let s = env.step(&action(k)).unwrap();
        let o = &s.observation;
        h.update(&o.rgb);
        for x in o.depth_m.iter().chain(&o.pose).chain(&o.goal_embedding) {
            h.update(x.to_bits().to_le_bytes());
        }
        h.update(s.reward.to_bits().to_le_bytes());
        h.update(info_text(&s.info).as_bytes());
        if s.terminated || s.truncated {
            env.reset(None, &ResetOptions::default()).unwrap();
        }
    }
    hex(h)
}

fn in_pool<T: Send>(threads: usize, f: impl FnOnce() -> T + Send) -> T {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap()
        .install(f)
}

#[test]
fn golden_env_observations_are_reproduced() {
    check(
        "nav env, noise none",
        &nav_rollout("none", 30),
        "8390bf4b7ef18e13594ca959fa73aedc8628d64e9e70c8c4bac957d2e00b1926",
    );
    check(
        "nav env, noise realsense",
        &nav_rollout("realsense", 20),
        "c7e8c7d39ad8d9024a9a3e9ed99a0978cd0b9503055532b8073ed8e058d5e088",
    );
    check(
        "vec env 3, noise none",
        &vec_rollout("none", 3, 30),
        "1b36447ad2cecf4ae73414c37de07887a455ca23060021b6d13b251e3bb4a241",
    );
    check(
        "vec env 3, noise realsense",
        &vec_rollout("realsense", 3, 20),
        "e27fdaf7a764254b8cf11a70f84518e75c053f18dee6f1317c55b513a76390e4",
    );
}

#[test]
fn observations_are_bit_identical_for_1_and_2_threads() {
    for noise in ["none", "realsense"] {
        let one = in_pool(1, || (nav_rollout(noise, 15), vec_rollout(noise, 5, 20)));
        let two = in_pool(2, || (nav_rollout(noise, 15), vec_rollout(noise, 5, 20)));
        assert_eq!(one, two, "noise {noise}");
    }
    let scene = apartment();
    let cams = cameras(&scene, Intrinsics::d435(96, 72));
    let r = Renderer::new(scene);
    let one = in_pool(1, || frames_digest(&r, &cams));
    let two = in_pool(2, || frames_digest(&r, &cams));
    assert_eq!(one, two);
}
