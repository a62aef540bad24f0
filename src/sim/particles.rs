//! Grain state, one `Vec` per field (structure of arrays). Index = grain id; grains are appended,
//! and removed only by `World::remove_grains`, which renumbers the contact histories' keys with
//! the ids it changes.

use crate::math::{Real, Vec3, Vec3A};

/// The grains of a world.
#[derive(Debug, Default, PartialEq)]
pub struct Particles {
    /// Centre positions x (m).
    pub x: Vec<Vec3>,
    /// Centre velocities v (m/s).
    pub v: Vec<Vec3>,
    /// Angular velocities ω (rad/s).
    pub omega: Vec<Vec3>,
    /// Contact force Σf on each grain from the last force evaluation (N); gravity is not included.
    pub force: Vec<Vec3A>,
    /// Contact torque Σ r × f about each centre (N·m).
    pub torque: Vec<Vec3A>,
    /// Radii R (m).
    pub radius: Vec<Real>,
    /// 1/m (1/kg), m = ρ (4/3) π R³.
    pub inv_mass: Vec<Real>,
    /// 1/I (1/(kg·m²)), I = (2/5) m R² (solid sphere).
    pub inv_inertia: Vec<Real>,
    /// Index into the world's material table.
    pub material: Vec<u32>,
}

impl Particles {
    /// Number of grains.
    pub fn len(&self) -> usize {
        self.x.len()
    }
    /// Whether there are no grains.
    pub fn is_empty(&self) -> bool {
        self.x.is_empty()
    }

    /// Appends a solid sphere of radius `radius` (m) and density `density` (kg/m³).
    pub fn push(&mut self, x: Vec3, v: Vec3, omega: Vec3, radius: Real, density: Real, material: u32) {
        let mass = crate::math::sphere_mass(density, radius);
        use super::push_slack;
        push_slack(&mut self.x, x);
        push_slack(&mut self.v, v);
        push_slack(&mut self.omega, omega);
        push_slack(&mut self.force, Vec3A::ZERO);
        push_slack(&mut self.torque, Vec3A::ZERO);
        push_slack(&mut self.radius, radius);
        push_slack(&mut self.inv_mass, 1.0 / mass);
        push_slack(&mut self.inv_inertia, 1.0 / (0.4 * mass * radius * radius));
        push_slack(&mut self.material, material);
    }

    /// Frees the slack of every array (done once when a world is made).
    pub fn shrink_to_fit(&mut self) {
        self.x.shrink_to_fit();
        self.v.shrink_to_fit();
        self.omega.shrink_to_fit();
        self.force.shrink_to_fit();
        self.torque.shrink_to_fit();
        self.radius.shrink_to_fit();
        self.inv_mass.shrink_to_fit();
        self.inv_inertia.shrink_to_fit();
        self.material.shrink_to_fit();
    }

    /// Keeps the grains whose `keep` is true, in their order.
    pub(crate) fn retain(&mut self, keep: &[bool]) {
        fn cut<T: Copy>(v: &mut Vec<T>, keep: &[bool]) {
            let mut k = 0;
            v.retain(|_| {
                k += 1;
                keep[k - 1]
            });
        }
        cut(&mut self.x, keep);
        cut(&mut self.v, keep);
        cut(&mut self.omega, keep);
        cut(&mut self.force, keep);
        cut(&mut self.torque, keep);
        cut(&mut self.radius, keep);
        cut(&mut self.inv_mass, keep);
        cut(&mut self.inv_inertia, keep);
        cut(&mut self.material, keep);
    }

    /// Mass of grain `i` (kg).
    pub fn mass(&self, i: usize) -> Real {
        1.0 / self.inv_mass[i]
    }

    /// Kinetic energy, translational plus rotational (J).
    pub fn kinetic_energy(&self) -> Real {
        let mut e = 0.0;
        for i in 0..self.len() {
            e += 0.5 * self.v[i].length_squared() / self.inv_mass[i] + 0.5 * self.omega[i].length_squared() / self.inv_inertia[i];
        }
        e
    }

    /// Total linear momentum Σ m v (kg·m/s).
    pub fn momentum(&self) -> Vec3 {
        (0..self.len()).fold(Vec3::ZERO, |p, i| p + self.v[i] / self.inv_mass[i])
    }

    /// Total angular momentum about the origin, Σ (x × m v + I ω) (kg·m²/s).
    pub fn angular_momentum(&self) -> Vec3 {
        (0..self.len()).fold(Vec3::ZERO, |l, i| l + self.x[i].cross(self.v[i]) / self.inv_mass[i] + self.omega[i] / self.inv_inertia[i])
    }

    /// Heap bytes held by the state arrays.
    pub fn heap_bytes(&self) -> usize {
        let v3 = std::mem::size_of::<Vec3>();
        let r = std::mem::size_of::<Real>();
        (self.x.capacity() + self.v.capacity() + self.omega.capacity()) * v3
            + (self.force.capacity() + self.torque.capacity()) * std::mem::size_of::<Vec3A>()
            + (self.radius.capacity() + self.inv_mass.capacity() + self.inv_inertia.capacity()) * r
            + self.material.capacity() * 4
    }
}

super::clone_by_field!(vecs Particles { x, v, omega, force, torque, radius, inv_mass, inv_inertia, material });

crate::persist::persist_fields!(Particles { x, v, omega, force, torque, radius, inv_mass, inv_inertia, material });
