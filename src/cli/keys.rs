//! `grainlab keys SCENE`: the scene's keys, one Markdown item a line (name, unit, default, valid
//! range, what it sets; docs/keys.md's lists are these). `grainlab outputs SCENE`: the keys of its
//! summary.json, a Markdown table (docs/outputs.md's).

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

/// Prints the summary keys of the scene `name`.
pub fn outputs(name: &str) -> Result<()> {
    let keys = crate::scene::dictionary::summary_keys(name)
        .ok_or_else(|| crate::error::Error::Scene(format!("outputs: the scene `{name}` has no summary dictionary")))?;
    print!("{}", crate::scene::dictionary::markdown(&keys));
    Ok(())
}
