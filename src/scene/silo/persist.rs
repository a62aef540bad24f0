//! A silo run's state file (`run silo --save-state`, `--load-state`; layout in
//! [`crate::persist`]): the scene's name and parameters, its phase and the clocks of the phases,
//! the pour's random state, the box's walls, the samples taken so far (profile, stress field,
//! force balance), then the world ([`World::save_state`]). Loaded, the run goes on with the same
//! bits as if it had never stopped.

use super::{ForceBalance, Mobilize, Phase, Silo, SiloParams};
use crate::error::{Error, Result};
use crate::persist::{Reader, Writer, decode_file, encode_file, persist_enum, persist_fields};

/// The kind of state in a silo's state file.
pub const STATE_KIND: &str = "silo";

persist_fields!(SiloParams {
    count,
    radius,
    material,
    wall_friction,
    wall_rolling_friction,
    rolling_model,
    rolling_stiffness,
    rolling_damping,
    length,
    width,
    top_pressure,
    seed,
    dt,
    skin,
    mobilize,
    mobilize_speed,
    mobilize_by,
    pour_speed,
    drop_height,
    batch_fraction,
    settle_energy,
    max_settle_time,
    slab,
    samples,
    stress_sample_every,
    threads,
    max_dt_fraction
});
persist_fields!(ForceBalance { floor, wall_friction, lid, weight });

persist_enum!(Phase, "phase", [Pouring, Settling, Loading, Mobilizing, Relaxing, Measuring, Done]);
persist_enum!(Mobilize, "mobilize_by", [Walls, Floor]);

impl Silo {
    /// The run's state file; `scene` is its name on the command line (`silo`, `silo-loaded`).
    pub fn save_state(&self, scene: &str) -> Result<Vec<u8>> {
        let mut w = Writer::default();
        w.put(&scene.to_string());
        self.put_state(&mut w)?;
        Ok(encode_file(STATE_KIND, w))
    }

    /// A run read from a state file (`name`, its path, is named in errors), with its scene's name.
    /// `threads` replaces the saved thread count (results do not depend on it).
    pub fn load_state(bytes: &[u8], name: &str, threads: Option<usize>) -> Result<(String, Silo)> {
        let mut r = decode_file(bytes, STATE_KIND, name)?;
        let in_file = |e: Error| Error::Scene(format!("{name}: {e}"));
        let scene: String = r.get("scene").map_err(in_file)?;
        let mut silo = Silo::get_state(&mut r, threads).map_err(in_file)?;
        silo.scene = match scene.as_str() {
            super::LOADED => super::LOADED,
            _ => super::PLAIN,
        };
        if !r.finished() {
            return Err(in_file(Error::Scene("state file damaged: bytes left after the world".into())));
        }
        Ok((scene, silo))
    }

    /// Appends the run's parameters, scene state and world to a payload.
    pub(crate) fn put_state(&self, w: &mut Writer) -> Result<()> {
        w.put(&self.params);
        w.put(&self.phase);
        w.put(&self.rng);
        w.put(&self.next_batch);
        w.put(&self.phase_start);
        w.put(&self.settled);
        w.put(&self.mobilization_before);
        w.put(&self.walls);
        w.put(&self.samples_taken);
        w.put(&self.next_sample);
        w.put(&self.accumulator);
        w.put(&self.field);
        w.put(&self.balance);
        self.world.save_state(w)
    }

    /// Reads what [`Silo::put_state`] wrote.
    pub(crate) fn get_state(r: &mut Reader, threads: Option<usize>) -> Result<Silo> {
        let mut params: SiloParams = r.get("params")?;
        if let Some(t) = threads {
            params.threads = t;
        }
        let mut silo = Silo::new(params)?;
        silo.phase = r.get("phase")?;
        silo.rng = r.get("rng")?;
        silo.next_batch = r.get("next_batch")?;
        silo.phase_start = r.get("phase_start")?;
        silo.settled = r.get("settled")?;
        silo.mobilization_before = r.get("mobilization_before")?;
        silo.walls = r.get("walls")?;
        silo.samples_taken = r.get("samples_taken")?;
        silo.next_sample = r.get("next_sample")?;
        silo.accumulator = r.get("accumulator")?;
        silo.field = r.get("field")?;
        silo.balance = r.get("balance")?;
        silo.world.load_state(r)?;
        let n = silo.world.walls().len();
        let w = &silo.walls;
        if [w.floor, w.x[0], w.x[1], w.z[0], w.z[1]].iter().chain(&w.lid).any(|&k| k >= n) {
            return Err(Error::Scene(format!("state file damaged: the box names a wall beyond the {n} walls")));
        }
        Ok(silo)
    }
}
