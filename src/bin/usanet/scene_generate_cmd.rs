//! `usanet scene generate`: write a procedurally generated Habitat scene dataset.

use std::path::PathBuf;

use anyhow::Context;
use clap::{Args, ValueEnum};
use indicatif::ProgressBar;
use usanet::scene::generate::{GeneratorConfig, Preset, generate, write_dataset};

/// Which kind of place to generate.
#[derive(Clone, Copy, Debug, ValueEnum)]
pub enum PresetArg {
    /// Four or five rooms: living room, kitchen, bedroom(s), bathroom, study.
    Apartment,
    /// A kitchen with a dining room, sometimes a laundry room.
    Kitchen,
    /// Open-plan office, meeting room, break room, sometimes a private office.
    Office,
    /// One open-plan room, sometimes with a bathroom.
    Studio,
    /// Five to ten rooms: living room, kitchen, dining room, bedrooms, bathrooms, ...
    House,
}

impl From<PresetArg> for Preset {
    fn from(p: PresetArg) -> Self {
        match p {
            PresetArg::Apartment => Preset::Apartment,
            PresetArg::Kitchen => Preset::Kitchen,
            PresetArg::Office => Preset::Office,
            PresetArg::Studio => Preset::Studio,
            PresetArg::House => Preset::House,
        }
    }
}

/// Arguments of `usanet scene generate`.
#[derive(Debug, Args)]
pub struct GenerateArgs {
    /// What to generate.
    #[arg(long, value_enum, default_value = "apartment")]
    pub preset: PresetArg,
    /// Random seed; the same seed writes byte-identical files.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Output folder (created; must be empty unless --force).
    #[arg(long)]
    pub out: PathBuf,
    /// Replace a dataset previously written into --out.
    #[arg(long)]
    pub force: bool,
    /// Optional JSON file with a full or partial GeneratorConfig (wall_height_m, door_width_m,
    /// robot_radius_m, furniture_density, ...); --preset and --seed override its values.
    #[arg(long)]
    pub config: Option<PathBuf>,
}

/// Runs `usanet scene generate`.
pub fn run(args: GenerateArgs) -> anyhow::Result<()> {
    let mut config = match &args.config {
        Some(path) => {
            let text = std::fs::read_to_string(path)
                .with_context(|| format!("reading {}", path.display()))?;
            serde_json::from_str::<GeneratorConfig>(&text)
                .with_context(|| format!("{}: invalid generator config", path.display()))?
        }
        None => GeneratorConfig::default(),
    };
    config.preset = args.preset.into();
    config.seed = args.seed;
    let spinner = ProgressBar::new_spinner();
    spinner.set_message(format!("generating {}", config.scene_name()));
    spinner.enable_steady_tick(std::time::Duration::from_millis(100));
    let scene = generate(&config)?;
    spinner.finish_and_clear();
    let paths = write_dataset(&scene, &args.out, args.force, &crate::progress::Bars::new())?;
    println!(
        "{}: {} rooms, {} doors, {} objects, {} triangles, {} files",
        scene.name,
        scene.layout.rooms.len(),
        scene.layout.doors.len(),
        scene.objects.len(),
        scene.triangle_count(),
        paths.files
    );
    println!("dataset config: {}", paths.dataset_config.display());
    println!("scene instance: {}", paths.scene_instance.display());
    Ok(())
}
