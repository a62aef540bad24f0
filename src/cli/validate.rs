//! `grainlab validate`: the analytic validation cases, as a table or one JSON object; the exit
//! code is non-zero if any check is out of its tolerance.

use crate::validate::{self, Check, ErrorKind};
use indicatif::{ProgressBar, ProgressStyle};
use serde_json::json;

/// Runs the groups named in `only` (all if empty); returns the exit code.
pub fn validate(json_out: bool, only: &[String]) -> i32 {
    let groups: Vec<_> = validate::groups().into_iter().filter(|g| only.is_empty() || only.iter().any(|o| o == g.name)).collect();
    let bar = if json_out { ProgressBar::hidden() } else { ProgressBar::new(groups.len() as u64) };
    bar.set_style(ProgressStyle::with_template("{bar:30} {pos}/{len} {msg}").unwrap());
    let mut checks: Vec<Check> = Vec::new();
    let mut failures = 0;
    for g in &groups {
        bar.set_message(g.title);
        match (g.run)() {
            Ok(c) => checks.extend(c),
            Err(e) => {
                bar.suspend(|| eprintln!("{}: error: {e}", g.name));
                failures += 1;
            }
        }
        bar.inc(1);
    }
    bar.finish_and_clear();
    failures += checks.iter().filter(|c| !c.passed()).count();
    if json_out {
        let cases: Vec<_> = checks
            .iter()
            .map(|c| {
                json!({
                    "case": c.case, "quantity": c.quantity, "measured": c.measured, "reference": c.reference,
                    "error": c.error, "tolerance": c.tolerance, "kind": format!("{:?}", c.kind), "passed": c.passed(),
                })
            })
            .collect();
        println!("{}", json!({ "passed": failures == 0, "failures": failures, "checks": cases }));
    } else {
        println!("{:<22} {:<52} {:>13} {:>13} {:>10} {:>9}  ", "case", "quantity", "measured", "reference", "error", "tol");
        for c in &checks {
            let (m, r) = match c.kind {
                ErrorKind::CurveL1 => (format!("{:.4}", c.measured), "paper".to_string()),
                ErrorKind::Condition => (format!("{:.4}", c.measured), "holds".to_string()),
                ErrorKind::Report if c.reference == 0.0 => (format!("{:.4}", c.measured), "paper".to_string()),
                _ => (format!("{:.6e}", c.measured), format!("{:.6e}", c.reference)),
            };
            println!(
                "{:<22} {:<52} {:>13} {:>13} {:>10.2e} {:>9.1e}  {}",
                c.case,
                c.quantity,
                m,
                r,
                c.error,
                c.tolerance,
                match (c.kind, c.passed()) {
                    (ErrorKind::Report, _) =>
                        if c.error <= c.tolerance {
                            "report: within"
                        } else {
                            "report: UNMET"
                        },
                    (_, true) => "ok",
                    _ => "FAIL",
                }
            );
        }
        let reported = checks.iter().filter(|c| c.kind == ErrorKind::Report).count();
        let unmet = checks.iter().filter(|c| c.kind == ErrorKind::Report && !(c.error <= c.tolerance)).count();
        println!("{reported} reported, not asserted ({unmet} outside the tolerance a check would use: see the quantity's text)");
        let failed_checks = checks.iter().filter(|c| !c.passed()).count();
        println!("validate: {} passed, {} failed", checks.len() - reported - failed_checks, failures);
    }
    if failures == 0 { 0 } else { 1 }
}
