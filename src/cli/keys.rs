//! `grainlab keys SCENE`: the scene's keys, one Markdown item a line (name, unit, default, valid
//! range, what it sets; the README's lists are these).

use crate::error::Result;

/// The key list of the scene `name`.
pub fn scene_keys(name: &str) -> Result<Vec<String>> {
    Ok((crate::scene::registry::find(name)?.keys)())
}

/// Prints the key list of the scene `name`.
pub fn keys(name: &str) -> Result<()> {
    for line in scene_keys(name)? {
        println!("{line}");
    }
    Ok(())
}
