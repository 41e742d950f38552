//! The scene: grains, walls, material and parameters — the state that is hashed.

use crate::engine::contact::WallSpring;
use crate::engine::geometry::periodic::{wrap_dx, wrap_x};
use crate::engine::geometry::Wall;
use crate::engine::grid::Neighbours;
use crate::engine::material::{ContactParams, Material};
use crate::engine::particles::Particles;
use crate::engine::parts::Parts;
use crate::engine::workspace::Workspace;
use crate::math::{Real, Vec3};
use sha2::{Digest, Sha256};

/// Standard gravity g₀ (m/s²), the paper's g: the one value of g in the
/// program ([`Params::for_grains`] points it down z).
pub const STANDARD_GRAVITY: Real = 9.81;

/// Numerical parameters of a run.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Params {
    /// Time step Δt (s).
    pub dt: Real,
    /// Gravitational acceleration (m/s²); (0, 0, −[`STANDARD_GRAVITY`]) in the paper.
    pub gravity: Vec3,
    /// Neighbour-list skin (m).
    pub skin: Real,
    /// Largest overlap allowed before the step is declared too large (m).
    pub max_overlap: Real,
    /// Grains whose centre falls below this height are removed (m).
    pub remove_below: Option<Real>,
}

impl Params {
    /// The defaults of SPEC §4 for grains of diameter `d` with material `m`:
    /// Δt = `fraction`·T_R, skin 0.2 d, overlap bound 5% of d, g = [`STANDARD_GRAVITY`] down z.
    pub fn for_grains(m: &Material, d: Real, fraction: Real) -> Params {
        Params {
            dt: fraction * m.rayleigh_time(0.5 * d),
            gravity: Vec3::new(0.0, 0.0, -STANDARD_GRAVITY),
            skin: 0.2 * d,
            max_overlap: 0.05 * d,
            remove_below: None,
        }
    }
}

/// Whether the force and torque arrays hold F, T of the scene's current state.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum ForceState {
    /// They do: the last step (or its first force evaluation) computed them.
    Current,
    /// They do not (a new scene, new walls): the next step computes them before its
    /// first kick.
    Outdated,
}

/// Everything a step needs and changes: the state [`Scene::state_hash`] hashes, the
/// constants it is computed with, and a [`Workspace`] that is never hashed.
#[derive(Clone, Debug)]
pub struct Scene {
    /// Grain state.
    pub particles: Particles,
    /// Walls, in a fixed order ([`Scene::walls`]; set with [`Scene::set_walls`], which
    /// keeps `wall_contacts` in step).
    pub(crate) walls: Vec<Wall>,
    /// Periodic length in x, if periodic; positions are kept in [−w/2, w/2).
    pub periodic_x: Option<Real>,
    /// Material of the grains and the walls ([`Scene::material`]; set with
    /// [`Scene::set_material`], which keeps the contact constants in step).
    pub(crate) material: Material,
    /// Numerical parameters.
    pub params: Params,
    /// Grain–grain contact constants derived from `material`.
    pub(crate) contact: ContactParams,
    /// Each wall's grain–wall contact constants, by wall index, derived from
    /// `material` and the wall's kind ([`ContactParams::grain_wall_of`]; the
    /// grain–grain ones without a wall material). Kept in step with `walls` and
    /// `material` by the setters.
    pub(crate) wall_contacts: Vec<ContactParams>,
    /// Simulated time (s).
    pub time: Real,
    /// Steps taken.
    pub steps: u64,
    /// Grains removed so far.
    pub removed: usize,
    /// Grain-steps taken so far: the sum over steps of the number of grains.
    pub grain_steps: u64,
    pub(crate) neighbours: Neighbours,
    /// Grain–wall springs, sorted by (slot, wall).
    pub(crate) wall_springs: Vec<WallSpring>,
    /// Whether `particles.force`/`torque` hold F(t), T(t) of the current state.
    pub(crate) forces: ForceState,
    /// What the step uses but does not hash: scratch, the parts and their threads.
    pub(crate) work: Workspace,
}

impl Scene {
    /// A scene at t = 0 from grains, walls and parameters.
    pub fn new(
        particles: Particles,
        walls: Vec<Wall>,
        periodic_x: Option<Real>,
        material: Material,
        params: Params,
    ) -> Scene {
        let mut s = Scene {
            particles,
            wall_contacts: wall_contacts(&material, &walls),
            walls,
            periodic_x,
            contact: ContactParams::new(&material),
            material,
            neighbours: Neighbours::new(params.skin),
            params,
            time: 0.0,
            steps: 0,
            removed: 0,
            grain_steps: 0,
            wall_springs: vec![],
            forces: ForceState::Outdated,
            work: Workspace::default(),
        };
        if let Some(w) = periodic_x {
            for p in &mut s.particles.pos {
                p.x = wrap_x(p.x, w);
            }
        }
        s
    }

    /// Runs the step of grains of one size on `threads` threads (1: the calling one).
    /// The bits do not depend on it (see [`crate::engine::parts`]). Fails if the threads
    /// cannot be started.
    pub fn set_threads(&mut self, threads: usize) -> Result<(), String> {
        self.work.parts = Parts::new(threads)?;
        Ok(())
    }

    /// [`Scene::set_threads`], with the step cut into `parts` parts whatever the cores
    /// (1 to [`crate::engine::team::PARTS_PER_THREAD`] per thread; `set_threads` cuts
    /// one per core the threads may use). The bits depend on neither: tests cut more
    /// parts than the machine has cores.
    pub fn set_threads_and_parts(&mut self, threads: usize, parts: usize) -> Result<(), String> {
        self.work.parts = Parts::with_parts(threads, parts)?;
        Ok(())
    }

    /// Threads the step runs on.
    pub fn threads(&self) -> usize {
        self.work.parts.threads()
    }

    /// Parts the step is cut into.
    pub fn parts(&self) -> usize {
        self.work.parts.parts()
    }

    /// Changes the neighbour skin (m). The pair list is rebuilt at the next step; the
    /// forces do not change, only which pairs are looked at.
    pub fn set_skin(&mut self, skin: Real) {
        self.params.skin = skin;
        self.neighbours.set_skin(skin);
    }

    /// Changes the time step (s) from the next step on: velocity Verlet carries over,
    /// since positions, velocities and forces are all at the same time between steps.
    pub fn set_time_step(&mut self, dt: Real) {
        self.params.dt = dt;
    }

    /// Material of the grains and the walls.
    pub fn material(&self) -> &Material {
        &self.material
    }

    /// Walls, in a fixed order.
    pub fn walls(&self) -> &[Wall] {
        &self.walls
    }

    /// Grain–grain contact constants derived from the material.
    pub fn contact(&self) -> &ContactParams {
        &self.contact
    }

    /// Each wall's grain–wall contact constants, by wall index.
    pub fn wall_contacts(&self) -> &[ContactParams] {
        &self.wall_contacts
    }

    /// Replaces the material of grains and walls (the contact constants with it) from
    /// the next step on; the springs carry over. The forces of the current state stay
    /// those of the old material until the next step computes them anew.
    pub fn set_material(&mut self, material: Material) {
        self.contact = ContactParams::new(&material);
        self.wall_contacts = wall_contacts(&material, &self.walls);
        self.material = material;
    }

    /// Replaces the walls (e.g. removes the lid), each with its kind's contact
    /// constants. Springs of walls whose index no longer exists are dropped; the
    /// others carry over.
    pub fn set_walls(&mut self, walls: Vec<Wall>) {
        let n = walls.len() as u32;
        self.wall_contacts = wall_contacts(&self.material, &walls);
        self.walls = walls;
        self.wall_springs.retain(|w| w.wall < n);
        self.forces = ForceState::Outdated;
    }

    /// Number of pairs in the neighbour list and number of list builds so far.
    pub fn neighbour_stats(&self) -> (usize, u64) {
        (self.neighbours.pairs.len(), self.neighbours.builds)
    }

    /// Number of touching grain pairs and grain–wall contacts (springs in use).
    pub fn contact_count(&self) -> (usize, usize) {
        let pairs = self.pair_overlaps().count();
        (pairs, self.wall_springs.len())
    }

    /// Overlapping pairs of the neighbour list: (pair index, unit normal j→i, overlap).
    fn pair_overlaps(&self) -> impl Iterator<Item = (usize, Vec3, Real)> + '_ {
        let p = &self.particles;
        self.neighbours
            .pairs
            .iter()
            .enumerate()
            .filter_map(move |(k, &[i, j])| {
                let (i, j) = (i as usize, j as usize);
                let mut d = p.pos[i] - p.pos[j];
                d.x = wrap_dx(d.x, self.periodic_x);
                let dist = d.length();
                let overlap = p.radius[i] + p.radius[j] - dist;
                (overlap > 0.0).then(|| (k, d / dist, overlap))
            })
    }

    /// Total mechanical energy (J): kinetic (translation and rotation), gravitational
    /// potential −m g·x, and the elastic energy of the normal springs,
    /// U = (2/5) k_n δ² = (8/15) Y* √R* δ^{5/2} per contact, plus ½ k_t |ξ|², with the
    /// grain–grain or the grain–wall constants.
    pub fn total_energy(&self) -> Real {
        let p = &self.particles;
        let mut e = p.kinetic_energy();
        for i in 0..p.len() {
            e -= p.mass[i] * self.params.gravity.dot(p.pos[i]);
        }
        let spring_energy = |c: &ContactParams, r_eff: Real, overlap: Real, xi: Vec3| {
            let s = (r_eff * overlap).sqrt();
            0.4 * c.kn * s * overlap * overlap + 0.5 * c.kt * s * xi.length_squared()
        };
        for (k, _, overlap) in self.pair_overlaps() {
            let [i, j] = self.neighbours.pairs[k];
            let (ri, rj) = (p.radius[i as usize], p.radius[j as usize]);
            e += spring_energy(
                &self.contact,
                ri * rj / (ri + rj),
                overlap,
                self.neighbours.springs[k],
            );
        }
        for ws in &self.wall_springs {
            let i = ws.slot as usize;
            if let Some(wc) = self.walls[ws.wall as usize].contact(p.pos[i], p.radius[i]) {
                let c = &self.wall_contacts[ws.wall as usize];
                e += spring_energy(c, p.radius[i], wc.overlap, ws.spring);
            }
        }
        e
    }

    /// SHA-256 of the whole dynamic state, as lowercase hex.
    ///
    /// Hashed, all little-endian: a format tag; the time and step count; for every
    /// grain in id order its id (u32), position, velocity, angular velocity, force,
    /// torque (f64 ×3 each), radius and mass; then every grain–grain spring that is
    /// not zero, in (idᵢ, idⱼ) order with idᵢ < idⱼ, as idᵢ, idⱼ, ξ seen from grain i;
    /// then every grain–wall spring in (id, wall) order as id, wall (u32), ξ. A zero
    /// spring and an absent one behave identically, and the slots grains sit in do not
    /// enter, so the hash depends on the physical state only, not on the skin or the
    /// storage order.
    pub fn state_hash(&self) -> String {
        let p = &self.particles;
        let mut h = Sha256::new();
        h.update(b"silo-state-v1");
        h.update(self.time.to_le_bytes());
        h.update(self.steps.to_le_bytes());
        h.update((p.len() as u64).to_le_bytes());
        let v3 = |h: &mut Sha256, v: Vec3| {
            h.update(v.x.to_le_bytes());
            h.update(v.y.to_le_bytes());
            h.update(v.z.to_le_bytes());
        };
        for i in p.by_id() {
            let i = i as usize;
            h.update(p.id[i].to_le_bytes());
            v3(&mut h, p.pos[i]);
            v3(&mut h, p.vel[i]);
            v3(&mut h, p.omega[i]);
            v3(&mut h, p.force[i]);
            v3(&mut h, p.torque[i]);
            h.update(p.radius[i].to_le_bytes());
            h.update(p.mass[i].to_le_bytes());
        }
        // Each spring as seen from the grain with the lower id (ξⱼᵢ = −ξᵢⱼ).
        let mut springs: Vec<(u32, u32, Vec3)> = self
            .neighbours
            .pairs
            .iter()
            .zip(&self.neighbours.springs)
            .filter(|(_, &xi)| xi != Vec3::ZERO)
            .map(|(&[i, j], &xi)| {
                let (a, b) = (p.id[i as usize], p.id[j as usize]);
                if a < b {
                    (a, b, xi)
                } else {
                    (b, a, -xi)
                }
            })
            .collect();
        springs.sort_unstable_by_key(|&(a, b, _)| (a, b));
        for (a, b, xi) in springs {
            h.update(a.to_le_bytes());
            h.update(b.to_le_bytes());
            v3(&mut h, xi);
        }
        let mut walls: Vec<(u32, u32, Vec3)> = self
            .wall_springs
            .iter()
            .map(|w| (p.id[w.slot as usize], w.wall, w.spring))
            .collect();
        walls.sort_unstable_by_key(|&(id, wall, _)| (id, wall));
        for (id, wall, xi) in walls {
            h.update(id.to_le_bytes());
            h.update(wall.to_le_bytes());
            v3(&mut h, xi);
        }
        hex(&h.finalize())
    }
}

/// The grain–wall contact constants of each of `walls`, by its kind.
fn wall_contacts(material: &Material, walls: &[Wall]) -> Vec<ContactParams> {
    walls
        .iter()
        .map(|w| ContactParams::grain_wall_of(material, w.kind()))
        .collect()
}

/// Lowercase hex of a byte string.
pub fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}
