//! Scene parameters given as `key=value` strings.

use crate::error::{Error, Result};

/// One documented key of a scene.
#[derive(Clone, Copy, Debug)]
pub struct KeySpec {
    /// The key.
    pub name: &'static str,
    /// Its unit ("m", "Pa", "" for dimensionless, "text" for a choice).
    pub unit: &'static str,
    /// What it sets, with its default.
    pub doc: &'static str,
}

/// A scene's parameters, settable by key.
pub trait SceneParams {
    /// The keys this scene accepts.
    fn keys() -> &'static [KeySpec];
    /// Sets one key from its text value.
    fn set(&mut self, key: &str, value: &str) -> Result<()>;
    /// Sets several `key=value` pairs in order.
    fn set_all<'a, I: IntoIterator<Item = (&'a str, &'a str)>>(&mut self, pairs: I) -> Result<()> {
        for (k, v) in pairs {
            self.set(k, v)?;
        }
        Ok(())
    }
    /// The error for an unknown key.
    fn unknown(key: &str) -> Error {
        Error::UnknownKey { key: key.to_string(), valid: Self::keys().iter().map(|k| k.name.to_string()).collect() }
    }
}

/// Parses a real number for `key`.
pub fn parse_real(key: &str, value: &str) -> Result<f64> {
    value.trim().parse::<f64>().ok().filter(|v| v.is_finite()).ok_or_else(|| Error::InvalidParameter {
        name: key.to_string(),
        value: value.to_string(),
        valid: "a finite number".to_string(),
    })
}

/// Parses a non-negative integer for `key`.
pub fn parse_count(key: &str, value: &str) -> Result<u64> {
    value.trim().parse::<u64>().map_err(|_| Error::InvalidParameter {
        name: key.to_string(),
        value: value.to_string(),
        valid: "a whole number ≥ 0".to_string(),
    })
}

/// Parses a boolean (`true`/`false`, `on`/`off`, `yes`/`no`, `1`/`0`) for `key`.
pub fn parse_bool(key: &str, value: &str) -> Result<bool> {
    match value.trim().to_ascii_lowercase().as_str() {
        "true" | "on" | "yes" | "1" => Ok(true),
        "false" | "off" | "no" | "0" => Ok(false),
        _ => Err(Error::InvalidParameter { name: key.to_string(), value: value.to_string(), valid: "true or false".to_string() }),
    }
}

/// Parses one of `choices` for `key`.
pub fn parse_choice<'a>(key: &str, value: &str, choices: &[&'a str]) -> Result<&'a str> {
    let v = value.trim();
    choices.iter().copied().find(|c| *c == v).ok_or_else(|| Error::InvalidParameter {
        name: key.to_string(),
        value: value.to_string(),
        valid: format!("one of {}", choices.join(", ")),
    })
}

/// Sets a grain-material key shared by the scenes (`density`, `youngs_modulus`, `poisson_ratio`,
/// `restitution`, `friction`, `shear_strength`); `None` when `key` is not one of them.
pub fn set_material_key(m: &mut crate::sim::Material, key: &str, value: &str) -> Option<Result<()>> {
    let slot = match key {
        "density" => &mut m.density,
        "youngs_modulus" => &mut m.youngs_modulus,
        "poisson_ratio" => &mut m.poisson_ratio,
        "restitution" => &mut m.restitution,
        "friction" => &mut m.friction,
        "shear_strength" => return Some(parse_real(key, value).map(|v| m.shear_strength = Some(v))),
        _ => return None,
    };
    Some(parse_real(key, value).map(|v| *slot = v))
}

/// Splits `key=value`.
pub fn split_assignment(s: &str) -> Result<(&str, &str)> {
    s.split_once('=').map(|(k, v)| (k.trim(), v.trim())).ok_or_else(|| Error::Scene(format!("expected key=value, got `{s}`")))
}
