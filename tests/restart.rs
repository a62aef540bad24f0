//! Restarts: a silo run saved to a state file in any phase and loaded again finishes with the same
//! bits as the run that never stopped (grains, contact histories, walls, lid, samples, profile),
//! whatever the thread count of the continuation; a damaged state file is refused with the reason.

mod common;

use grainlab::scene::SceneParams;
use grainlab::scene::silo::{Phase, Silo, SiloParams};

/// Everything a finished run reports, as text: `{:?}` of an f64 is its shortest round-trip
/// decimal, so equal text is equal bits.
fn outcome(s: &Silo) -> String {
    let w = &s.world;
    format!(
        "{:x} {} {:?} {:?} {:?} {:?} {:?} {:?}",
        w.state_hash(),
        w.steps(),
        w.time(),
        w.pairs().hist,
        w.wall_pairs().hist,
        w.walls(),
        s.profile().expect("measured"),
        (s.force_balance(), &s.settled, s.mobilization_before, s.stress_field().expect("measured")),
    )
}

/// Runs `params` to the end, saving its state a few steps into every phase; returns the final
/// outcome and the states, each with the phase it was saved in.
fn unbroken(params: &SiloParams, name: &str) -> (String, Vec<(Phase, Vec<u8>)>) {
    let mut s = Silo::new(params.clone()).unwrap();
    let mut states: Vec<(Phase, Vec<u8>)> = Vec::new();
    while s.phase() != Phase::Done {
        if states.last().map(|(p, _)| *p) != Some(s.phase()) {
            // A few steps into the phase, off any multiple of the phases' 50-step checks.
            s.advance(37).unwrap();
            if s.phase() != Phase::Done {
                states.push((s.phase(), s.save_state(name).unwrap()));
            }
        }
        s.advance(500).unwrap();
    }
    (outcome(&s), states)
}

fn check_continuations(params: SiloParams, name: &str, phases: &[Phase]) {
    let (reference, states) = unbroken(&params, name);
    let saved: Vec<Phase> = states.iter().map(|(p, _)| *p).collect();
    for p in phases {
        assert!(saved.contains(p), "no state saved while {}: saved in {saved:?}", p.name());
    }
    for (k, (phase, bytes)) in states.iter().filter(|(p, _)| phases.contains(p)).enumerate() {
        let threads = if k % 2 == 0 { 1 } else { 2 };
        let (scene, mut s) = Silo::load_state(bytes, "state", Some(threads)).unwrap();
        assert_eq!(scene, name);
        assert_eq!(s.phase(), *phase);
        while s.phase() != Phase::Done {
            s.advance(211).unwrap();
        }
        assert!(outcome(&s) == reference, "continued from {} on {threads} threads: not the unbroken run's bits", phase.name());
    }
}

#[test]
fn a_silo_saved_in_any_phase_continues_with_the_same_bits() {
    let params = SiloParams { count: 300, ..SiloParams::default() };
    check_continuations(params, "silo", &[Phase::Pouring, Phase::Settling, Phase::Mobilizing, Phase::Relaxing, Phase::Measuring]);
}

#[test]
fn a_loaded_silo_saved_while_its_lid_comes_down_continues_with_the_same_bits() {
    let mut params = SiloParams::loaded();
    params.set("count", "300").unwrap();
    params.set("samples", "4").unwrap();
    check_continuations(params, "silo-loaded", &[Phase::Loading, Phase::Measuring]);
}

#[test]
fn damaged_state_files_are_refused_with_the_reason() {
    let mut s = Silo::new(SiloParams { count: 60, ..SiloParams::default() }).unwrap();
    s.advance(300).unwrap();
    let good = s.save_state("silo").unwrap();
    let err = |b: &[u8]| Silo::load_state(b, "run.state", None).err().expect("refused").to_string();
    let mut flipped = good.clone();
    let k = good.len() / 2;
    flipped[k] ^= 0x10;
    let e = err(&flipped);
    assert!(e.starts_with("run.state: ") && e.contains("checksum does not match"), "{e}");
    assert!(err(&good[..good.len() - 100]).contains("checksum"), "{}", err(&good[..good.len() - 100]));
    let e = err(b"0.001 0.002 0.003 0.001\n");
    assert!(e.contains("not a grainlab state file"), "{e}");
    let mut future = good.clone();
    future[16..20].copy_from_slice(&2u32.to_le_bytes());
    let e = err(&future);
    assert!(e.contains("format version 2"), "{e}");
    assert!(Silo::load_state(&good, "run.state", None).is_ok());
}

/// A small drag (a 400-grain bed, a 4 mm rod dragged 6 mm) saved while the bed is prepared,
/// while it settles around the rod and while the rod moves, continues with the same force
/// samples, grains and result as the unbroken run.
#[test]
fn a_drag_saved_in_any_phase_continues_with_the_same_bits() {
    use grainlab::scene::drag::{Drag, DragParams, DragPhase};
    let mut p = DragParams::default();
    p.set_all(common::SMALL_DRAG.into_iter().chain([("drag_distance", "0.006"), ("sample_every", "5")])).unwrap();
    let outcome = |d: &Drag| {
        let w = d.current_world();
        format!("{:x} {} {:?} {:?} {:?}", w.state_hash(), w.steps(), w.bodies(), d.samples, d.result().unwrap())
    };
    let mut d = Drag::new(p).unwrap();
    let mut states: Vec<(DragPhase, Vec<u8>)> = Vec::new();
    while d.phase() != DragPhase::Done {
        if states.last().map(|(p, _)| *p) != Some(d.phase()) {
            d.advance(37).unwrap();
            if d.phase() != DragPhase::Done {
                states.push((d.phase(), d.save_state().unwrap()));
            }
        }
        d.advance(500).unwrap();
    }
    let reference = outcome(&d);
    let saved: Vec<_> = states.iter().map(|(p, _)| *p).collect();
    assert_eq!(saved, [DragPhase::Bed, DragPhase::Settling, DragPhase::Dragging]);
    for (k, (phase, bytes)) in states.iter().enumerate() {
        let threads = 1 + k % 2;
        let mut c = Drag::load_state(bytes, "drag.state", Some(threads)).unwrap();
        assert_eq!(c.phase(), *phase);
        while c.phase() != DragPhase::Done {
            c.advance(211).unwrap();
        }
        assert!(outcome(&c) == reference, "continued from {} on {threads} threads: not the unbroken run's bits", phase.name());
    }
    let e = Silo::load_state(&states[0].1, "drag.state", None).err().unwrap().to_string();
    assert!(e.contains("a state of a `drag` run, not of a `silo` run"), "{e}");
}
