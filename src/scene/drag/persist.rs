//! A drag run's state file (`run drag --save-state`, `--load-state`; layout in
//! [`crate::persist`]): the parameters, the bed's whole silo run ([`Silo`]'s part), the phase and
//! its clock, the force samples so far, the drag's world with the intruder once it is in, and
//! the bed at rest with it once measured, and the stress field sampled around it.
//! The bed's profile and Janssen analysis are computed again from the bed's saved samples (the
//! same bits). Loaded, the run goes on as if it had never stopped.

use super::{AtRest, Drag, DragParams, DragPhase, IntruderShape};
use crate::analysis::drag::{ForceSample, WallForces};
use crate::error::{Error, Result};
use crate::persist::{Writer, decode_file, encode_file, persist_enum, persist_fields};
use crate::scene::silo::Silo;

/// The kind of state in a drag's state file.
pub const STATE_KIND: &str = "drag";

persist_fields!(DragParams {
    bed,
    shape,
    diameter,
    depth,
    start,
    speed,
    intruder_friction,
    drag_distance,
    force_sample_every,
    field_every
});
persist_fields!(ForceSample { time, x, force, torque, walls });
persist_fields!(WallForces { ends, sides, floor });
persist_fields!(AtRest { accumulator, floor, wall_friction, intruder, weight });

persist_enum!(IntruderShape, "intruder_shape", [Cylinder, Sphere]);
persist_enum!(DragPhase, "phase", [Bed, Settling, Dragging, Done]);

impl Drag {
    /// The run's state file.
    pub fn save_state(&self) -> Result<Vec<u8>> {
        let mut w = Writer::default();
        w.put(&self.params);
        self.bed.put_state(&mut w)?;
        w.put(&self.phase);
        w.put(&self.phase_start);
        w.put(&self.samples);
        w.put(&self.removed);
        w.put(&self.record_forces);
        w.put(&self.world.is_some());
        if let Some(world) = &self.world {
            world.save_state(&mut w)?;
        }
        w.put(&self.at_rest);
        w.put(&self.field);
        Ok(encode_file(STATE_KIND, w))
    }

    /// A run read from a state file (`name`, its path, is named in errors); `threads` replaces
    /// the saved thread count (results do not depend on it).
    pub fn load_state(bytes: &[u8], name: &str, threads: Option<usize>) -> Result<Drag> {
        let mut r = decode_file(bytes, STATE_KIND, name)?;
        let in_file = |e: Error| Error::Scene(format!("{name}: {e}"));
        let mut read = || -> Result<Drag> {
            let mut params: DragParams = r.get("params")?;
            if let Some(t) = threads {
                params.bed.threads = t;
            }
            let bed = Silo::get_state(&mut r, threads)?;
            let mut drag = Drag::with_bed(params, bed);
            drag.phase = r.get("phase")?;
            drag.phase_start = r.get("phase_start")?;
            drag.samples = r.get("samples")?;
            drag.removed = r.get("removed")?;
            drag.record_forces = r.get("record_forces")?;
            if r.get::<bool>("world")? {
                // The drag's world has the bed's settings; its state (with the intruder) is read in.
                let mut world = drag.bed.world.clone();
                world.load_state(&mut r)?;
                if world.bodies().len() != 1 {
                    return Err(Error::Scene("state file damaged: the drag's world has no intruder".into()));
                }
                drag.world = Some(world);
                let profile = drag.bed.profile()?;
                let analysis = crate::analysis::janssen::analyse(&profile);
                drag.profile = Some((profile, analysis));
            }
            drag.at_rest = r.get("at_rest")?;
            drag.field = r.get("field")?;
            if !r.finished() {
                return Err(Error::Scene("state file damaged: bytes left after the world".into()));
            }
            Ok(drag)
        };
        read().map_err(in_file)
    }
}
