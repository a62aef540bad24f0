//! Errors of the core. Every message names the parameter, its value and the valid range, or, for
//! a run that went unstable, the step, the grains and the overlap that tripped the guard.

use std::fmt;

/// An error from building or stepping a world, or from a scene's parameters.
#[derive(Clone, Debug, PartialEq)]
pub enum Error {
    /// A parameter outside its valid range.
    InvalidParameter {
        /// The parameter's name as the user gives it (e.g. `poisson_ratio`, `material[0].density`).
        name: String,
        /// The offending value, formatted.
        value: String,
        /// The valid range, in words (e.g. `-1 < ν < 0.5`).
        valid: String,
    },
    /// An unknown key in a scene's parameters.
    UnknownKey {
        /// The key given.
        key: String,
        /// The keys that the scene accepts.
        valid: Vec<String>,
    },
    /// The time step exceeds the allowed fraction of the critical step.
    TimeStepTooLarge {
        /// The time step given (s).
        dt: f64,
        /// The critical step of the grains and walls (s).
        critical: f64,
        /// Which criterion binds (see [`crate::sim::CriticalStep::limit`]).
        criterion: &'static str,
        /// The largest dt allowed, as a fraction of `critical`.
        fraction: f64,
    },
    /// Two grains (or a grain and a wall) overlap at set-up beyond the allowed fraction.
    InitialOverlap {
        /// What overlaps, e.g. "grains 3 and 7" or "grain 3 and wall 1".
        what: String,
        /// Overlap divided by the smaller radius.
        ratio: f64,
        /// The allowed ratio.
        limit: f64,
    },
    /// A grain lies outside its container at set-up.
    OutsideContainer {
        /// Grain index.
        grain: usize,
        /// Wall index.
        wall: usize,
        /// Signed distance of the centre from the wall plane (m); negative is outside.
        distance: f64,
    },
    /// The run went unstable; the world keeps the state of the last good step.
    Unstable {
        /// The step that failed (the world holds the state after step − 1).
        step: u64,
        /// What happened, with grain ids and the overlap/radius ratio.
        reason: String,
    },
    /// A scene-level failure (I/O of a packing file, a malformed value).
    Scene(String),
}

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Error::InvalidParameter { name, value, valid } => {
                write!(f, "invalid parameter `{name}` = {value}: valid range is {valid}")
            }
            Error::UnknownKey { key, valid } => {
                write!(f, "unknown key `{key}`")?;
                if let Some(near) = closest(key, valid) {
                    write!(f, " (did you mean `{near}`?)")?;
                }
                write!(f, "; valid keys are: {}", valid.join(", "))
            }
            Error::TimeStepTooLarge { dt, critical, criterion, fraction } => write!(
                f,
                "invalid parameter `dt` = {dt:.4e} s: valid range is 0 < dt ≤ {:.4e} s, {fraction} × the critical \
                 step {critical:.4e} s of these grains and walls (the {criterion} limit); dt is {:.3} × the critical step",
                fraction * critical,
                dt / critical
            ),
            Error::InitialOverlap { what, ratio, limit } => {
                write!(f, "initial overlap of {what} is {ratio:.4} of the smaller radius; valid range is ≤ {limit}")
            }
            Error::OutsideContainer { grain, wall, distance } => write!(
                f,
                "grain {grain} lies outside the container: its centre is {distance:.4e} m from wall {wall} \
                 (valid range: ≥ 0, inside)"
            ),
            Error::Unstable { step, reason } => {
                write!(f, "run went unstable at step {step}: {reason}; the world keeps the state after step {}", step.saturating_sub(1))
            }
            Error::Scene(msg) => write!(f, "{msg}"),
        }
    }
}

impl std::error::Error for Error {}

/// Result type of the core.
pub type Result<T> = std::result::Result<T, Error>;

/// Checks that `value` lies in a range; `valid` describes it for the message.
pub fn check(name: &str, value: f64, ok: bool, valid: &str) -> Result<()> {
    if ok && value.is_finite() {
        Ok(())
    } else {
        Err(Error::InvalidParameter { name: name.to_string(), value: format!("{value}"), valid: valid.to_string() })
    }
}

/// Checks value > 0 (and finite).
pub fn check_positive(name: &str, value: f64, unit: &str) -> Result<()> {
    check(name, value, value > 0.0, format!("> 0 {unit}").trim_end())
}

/// The valid key nearest to a misspelt `key`: the fewest single-character edits (Levenshtein),
/// at most a third of the key's length (and at least one), the first of equals.
fn closest<'a>(key: &str, valid: &'a [String]) -> Option<&'a str> {
    let key: Vec<char> = key.to_lowercase().chars().collect();
    let limit = (key.len() / 3).max(1);
    let distance = |b: &str| {
        let b: Vec<char> = b.chars().collect();
        let mut row: Vec<usize> = (0..=b.len()).collect();
        for (i, &a) in key.iter().enumerate() {
            let mut diagonal = row[0];
            row[0] = i + 1;
            for (j, &c) in b.iter().enumerate() {
                let next = (diagonal + usize::from(a != c)).min(row[j] + 1).min(row[j + 1] + 1);
                diagonal = row[j + 1];
                row[j + 1] = next;
            }
        }
        row[b.len()]
    };
    valid.iter().map(|v| (distance(v), v)).filter(|(d, _)| *d <= limit).min_by_key(|(d, _)| *d).map(|(_, v)| v.as_str())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_misspelt_key_is_answered_with_the_nearest() {
        let valid: Vec<String> = ["friction", "wall_friction", "radius", "count"].map(String::from).to_vec();
        let msg = |k: &str| Error::UnknownKey { key: k.into(), valid: valid.clone() }.to_string();
        assert!(msg("frction").contains("did you mean `friction`?"), "{}", msg("frction"));
        assert!(msg("wall_frictoin").contains("did you mean `wall_friction`?"));
        assert!(msg("Radius").contains("did you mean `radius`?"));
        // Nothing near: no guess, the list only.
        let far = msg("temperature");
        assert!(!far.contains("did you mean") && far.contains("valid keys are: friction, wall_friction"), "{far}");
    }
}
