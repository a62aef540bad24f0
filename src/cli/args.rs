//! Options shared by several commands, flattened into each: the scene and its `--set` overrides,
//! a settled packing to start from, and the closed choices as clap value enums.

use crate::error::Result;
use crate::math::{Real, Vec3};
use std::path::{Path, PathBuf};

/// The vertical axis of a packing file.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, clap::ValueEnum)]
pub enum Up {
    /// grainlab's.
    #[default]
    Y,
    /// LAMMPS's and LIGGGHTS's.
    Z,
}

/// `--set KEY=VALUE`, repeatable.
#[derive(clap::Args, Clone, Debug, Default)]
pub struct SetArgs {
    /// A parameter override, `key=value` (repeatable; `grainlab keys SCENE` lists the keys).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
}

/// A settled packing to start from.
#[derive(clap::Args, Clone, Debug, Default)]
pub struct PackingArgs {
    /// Start from this settled packing (`x y z r` per line, metres) instead of pouring.
    #[arg(long, value_name = "FILE")]
    pub packing: Option<PathBuf>,
    /// The vertical axis of the packing file.
    #[arg(long, value_enum, default_value_t = Up::Y, requires = "packing")]
    pub packing_up: Up,
}

impl PackingArgs {
    /// The packing's grains in grainlab's frame, if one is given.
    pub fn read(&self) -> Result<Option<Vec<(Vec3, Real)>>> {
        self.packing.as_deref().map(|p| read_packing(p, self.packing_up)).transpose()
    }
}

/// A scene (a name of the registry or a TOML scene file), its overrides and its packing: what
/// `run`, `export` and `sweep` take.
#[derive(clap::Args, Clone, Debug)]
pub struct SceneArgs {
    /// The scene: silo, silo-loaded, impact, drag, or a TOML scene file whose `scene` key names one.
    #[arg(value_name = "SCENE")]
    pub scene: String,
    #[command(flatten)]
    pub set: SetArgs,
    #[command(flatten)]
    pub packing: PackingArgs,
}

/// Reads a packing file whose vertical axis is `up` into grainlab's frame (y up).
pub fn read_packing(path: &Path, up: Up) -> Result<Vec<(Vec3, Real)>> {
    let text = super::io::read_text(path, "the packing")?;
    let mut grains = crate::scene::packing::parse_packing(&text)?;
    if up == Up::Z {
        for (x, _) in &mut grains {
            *x = Vec3::new(x.x, x.z, x.y);
        }
    }
    Ok(grains)
}
