//! The plan: a tier expanded into its realisations, each fully specified
//! ([`RealisationSpec`]), with the seed each draws and the list of what the tier
//! changed from the paper ([`Plan::reductions`]).

use super::bounds::check_derived;
use super::overrides::per_grain;
use super::{
    CellSpec, FrameSpec, Loaded, Manifest, ManifestError, Overrides, ProtocolSpec, SystemSpec,
    Tier, Variant,
};
use crate::engine::geometry::{Cell, Container};
use crate::engine::material::{Elasticity, Material};
use crate::math::Real;
use crate::protocol::Protocol;
use sha2::{Digest, Sha256};

/// One realisation of a tier, fully specified.
#[derive(Clone, Debug, PartialEq)]
pub struct RealisationSpec {
    /// Index in the tier's list (what `--only` selects).
    pub index: usize,
    /// Silo or hopper.
    pub container: Container,
    /// Outlet width D (d).
    pub outlet_d: Real,
    /// Angle α (degrees).
    pub angle_deg: Real,
    /// Replica number within the system.
    pub replica: u32,
    /// The cell.
    pub cell: Cell,
    /// The protocol, with its derived seed.
    pub protocol: Protocol,
    /// Whether to accumulate velocity profiles.
    pub profiles: bool,
    /// Whether to write an MCAP trajectory.
    pub mcap: bool,
    /// The material (a variant may soften it).
    pub material: Material,
    /// The variant's name; None for the reference.
    pub variant: Option<String>,
    /// For a paired variant ([`Variant::paired`]): the packing it starts from, the
    /// reference replica's (same system, same replica) instead of settling its own.
    pub start: Option<Box<Packing>>,
}

/// What a settled packing is a pure function of: the pour and settling run in `cell`
/// with its lid closed, at `material`, with `protocol`'s grains, seed, time step and
/// settling criteria.
#[derive(Clone, Debug, PartialEq)]
pub struct Packing {
    /// The cell (its lid closed for the pour).
    pub cell: Cell,
    /// The material the grains settle at.
    pub material: Material,
    /// The protocol of the pour and settling.
    pub protocol: Protocol,
}

/// The file-name stem of a realisation (see [`RealisationSpec::stem`]).
pub fn stem(
    variant: Option<&str>,
    container: Container,
    outlet_d: Real,
    angle_deg: Real,
    replica: u32,
) -> String {
    let c = match container {
        Container::Silo => "silo",
        Container::Hopper => "hopper",
    };
    let v = variant.map_or(String::new(), |v| format!("{v}-"));
    format!("{v}{c}-D{outlet_d}-a{angle_deg}-r{replica:03}")
}

impl RealisationSpec {
    /// A file-name stem naming the realisation, e.g. `silo-D5.5-a45-r003`, prefixed
    /// by its variant's name (`dt0.2-silo-D5.5-a45-r003`).
    pub fn stem(&self) -> String {
        stem(
            self.variant.as_deref(),
            self.container,
            self.outlet_d,
            self.angle_deg,
            self.replica,
        )
    }

    /// Grain-steps per simulated second: grains / Δt.
    pub fn grain_steps_per_second(&self) -> Real {
        self.protocol.grains as Real / self.protocol.dt(&self.material)
    }

    /// The grain-steps it is expected to cost: its expected settling and discharge
    /// times ([`Protocol::expected_times`]) at [`Self::grain_steps_per_second`]; what
    /// progress bars and ETAs count.
    pub fn expected_grain_steps(&self) -> Real {
        let (settle, discharge) = self.protocol.expected_times(self.outlet_d);
        (settle + discharge) * self.grain_steps_per_second()
    }

    /// The packing it discharges from: its paired reference's ([`Self::start`]), or the
    /// one it settles itself.
    pub fn packing(&self) -> Packing {
        match &self.start {
            Some(p) => (**p).clone(),
            None => Packing {
                cell: self.cell.clone(),
                material: self.material,
                protocol: self.protocol.clone(),
            },
        }
    }
}

/// A tier expanded: what to run and how it differs from the paper.
#[derive(Clone, Debug)]
pub struct Plan {
    /// The tier's name.
    pub tier: String,
    /// Every realisation, in index order.
    pub realisations: Vec<RealisationSpec>,
    /// "field: paper value → tier value" for every value the tier changed.
    pub reductions: Vec<String>,
    /// Frames recorded during the discharge, interval and skip.
    pub frames: FrameSpec,
    /// SHA-256 of the manifest file's bytes.
    pub manifest_sha256: String,
}

/// How many realisations tier `t` plans, counted without building them.
pub(super) fn planned_count(m: &Manifest, t: &Tier) -> u128 {
    let mut n: u128 = 0;
    for v in variants_of(m, t) {
        for (k, s) in m.systems.iter().enumerate() {
            if let Some((outlets, angles, reps)) = selection(t, v, k, s) {
                n += outlets.len() as u128 * angles.len() as u128 * reps.max(0) as u128;
            }
        }
    }
    n
}

/// The reference (`None`) and the variants tier `t` runs, in manifest order.
fn variants_of<'a>(m: &'a Manifest, t: &Tier) -> Vec<Option<&'a Variant>> {
    std::iter::once(None)
        .chain(
            m.variants
                .iter()
                .filter(|v| t.variants.as_ref().is_none_or(|sel| sel.contains(&v.name)))
                .map(Some),
        )
        .collect()
}

/// What tier `t` with variant `v` runs of system `s` (index `k`): its outlets, angles
/// and realisations per system; `None` when the variant leaves the system out.
pub(super) fn selection(
    t: &Tier,
    v: Option<&Variant>,
    k: usize,
    s: &SystemSpec,
) -> Option<(Vec<Real>, Vec<Real>, i64)> {
    if v.is_some_and(|v| v.systems.as_ref().is_some_and(|only| !only.contains(&k))) {
        return None;
    }
    // The system's values that the tier's subset keeps (all, without one).
    let pick = |all: &[Real], sub: &Option<Vec<Real>>| -> Vec<Real> {
        all.iter()
            .copied()
            .filter(|x| sub.as_ref().is_none_or(|sub| sub.contains(x)))
            .collect()
    };
    let (outlets, angles) = (
        pick(&s.outlets_d, &t.outlets_d),
        pick(&s.angles_deg, &t.angles_deg),
    );
    // A variant's count replaces the system's (a reduced scene may need more runs
    // than the reference to resolve the same difference); a tier's count caps both.
    let own = v.and_then(|v| v.realisations).unwrap_or(s.realisations);
    let reps = t.realisations.map_or(own, |r| r.min(own));
    Some((outlets, angles, reps))
}

/// The seed of one realisation: the first 8 bytes (little-endian) of
/// SHA-256("silo-seed-v1" ‖ seed ‖ container ‖ D ‖ α ‖ replica), all little-endian.
/// It depends on the system and replica, never on the tier or the index, so a
/// realisation of a smaller tier is the same realisation as in the paper tier when
/// its scene is the same.
pub fn realisation_seed(
    seed: u64,
    container: Container,
    outlet_d: Real,
    angle_deg: Real,
    replica: u32,
) -> u64 {
    let mut h = Sha256::new();
    h.update(b"silo-seed-v1");
    h.update(seed.to_le_bytes());
    h.update([container as u8]);
    h.update(outlet_d.to_le_bytes());
    h.update(angle_deg.to_le_bytes());
    h.update(replica.to_le_bytes());
    u64::from_le_bytes(h.finalize()[..8].try_into().unwrap())
}

/// The seed of a replica under common random numbers (a variant with
/// `shared_packings`): SHA-256("silo-seed-shared-v1" ‖ seed ‖ container ‖ replica), the
/// same for every D and α of the container.
pub fn shared_seed(seed: u64, container: Container, replica: u32) -> u64 {
    let mut h = Sha256::new();
    h.update(b"silo-seed-shared-v1");
    h.update(seed.to_le_bytes());
    h.update([container as u8]);
    h.update(replica.to_le_bytes());
    u64::from_le_bytes(h.finalize()[..8].try_into().unwrap())
}

/// The packing of the reference's realisation of (`container`, D, α, `replica`) among
/// those planned so far (the reference comes first in a plan).
fn reference_packing(
    planned: &[RealisationSpec],
    container: Container,
    outlet_d: Real,
    angle_deg: Real,
    replica: u32,
) -> Option<Packing> {
    planned
        .iter()
        .find(|s| {
            s.variant.is_none()
                && s.container == container
                && s.outlet_d == outlet_d
                && s.angle_deg == angle_deg
                && s.replica == replica
        })
        .map(RealisationSpec::packing)
}

impl Tier {
    /// The manifest's frames with this tier's changes.
    pub fn frames_of(&self, paper: &FrameSpec) -> FrameSpec {
        FrameSpec {
            interval: paper.interval,
            count: self.frames.unwrap_or(paper.count),
            skip: self.frames_skip.unwrap_or(paper.skip),
            profile_realisations: self
                .profile_realisations
                .unwrap_or(paper.profile_realisations),
            mcap_realisations: self.mcap_realisations.unwrap_or(paper.mcap_realisations),
            profile_window: paper.profile_window,
        }
    }
}

impl Manifest {
    /// The protocol and cell after tier `t`'s overrides and then variant `v`'s (before
    /// the variant's factors).
    pub fn values(&self, t: &Tier, v: Option<&Variant>) -> (ProtocolSpec, CellSpec) {
        let (mut p, mut c) = (self.protocol.clone(), self.cell.clone());
        t.set.apply(&mut p, &mut c);
        if let Some(v) = v {
            v.set.apply(&mut p, &mut c);
        }
        (p, c)
    }
}

/// What a variant (or the reference) runs in a tier: its protocol values, grains, end
/// count and width after its factors, and its material and seeds.
struct Scene {
    /// The protocol values after the tier's and the variant's overrides, the
    /// kinetic-energy threshold per grain.
    protocol: ProtocolSpec,
    /// Grains poured, after the factors.
    grains: usize,
    /// End count, after the factors.
    end: usize,
    /// Cell width (d), after the width factor.
    width: Real,
    /// The material, Young's modulus times the factor.
    material: Material,
    /// Common random numbers: one pour per replica.
    shared: bool,
    /// Stop the discharge once the rate window has closed.
    stop_at_window: bool,
}

impl Loaded {
    /// Expands tier `tier` into its realisations, in index order: systems in manifest
    /// order, then outlets, then angles, then replicas.
    pub fn plan(&self, tier: &str) -> Result<Plan, ManifestError> {
        let m = &self.manifest;
        let t = m.tiers.get(tier).ok_or_else(|| ManifestError::NoTier {
            file: self.path.clone(),
            tier: tier.to_string(),
            available: m.tiers.keys().cloned().collect::<Vec<_>>().join(", "),
        })?;
        let frames = t.frames_of(&m.frames);
        let reductions = reductions(m, t, &frames);
        let mut realisations = vec![];
        for variant in variants_of(m, t) {
            let scene = scene(m, t, variant);
            for (k, s) in m.systems.iter().enumerate() {
                let Some((outlets, angles, reps)) = selection(t, variant, k, s) else {
                    continue;
                };
                for &outlet in &outlets {
                    for &angle in &angles {
                        let at = (k, s, outlet, angle, reps);
                        self.plan_system(tier, variant, &scene, at, &frames, &mut realisations)?;
                    }
                }
            }
        }
        Ok(Plan {
            tier: tier.to_string(),
            realisations,
            reductions,
            frames,
            manifest_sha256: self.sha256(),
        })
    }

    /// Appends the `reps` replicas of system `k` (`s`) at one outlet and angle, for
    /// `variant` (None: the reference) with its `scene`, to `planned`.
    fn plan_system(
        &self,
        tier: &str,
        variant: Option<&Variant>,
        scene: &Scene,
        (k, s, outlet, angle, reps): (usize, &SystemSpec, Real, Real, i64),
        frames: &FrameSpec,
        planned: &mut Vec<RealisationSpec>,
    ) -> Result<(), ManifestError> {
        let m = &self.manifest;
        let d = m.grain_diameter;
        let v = variant.cloned().unwrap_or_default();
        let reps = reps as u32;
        let cell = Cell::new(
            s.container,
            scene.width * d,
            m.cell.gap_d * d,
            outlet * d,
            angle,
            m.cell.bevel_run_d * d,
            d,
        )
        .map_err(|e| ManifestError::Value {
            file: self.path.clone(),
            field: match variant {
                Some(v) => format!("variants `{}` on systems[{k}]", v.name),
                None => format!("systems[{k}]"),
            },
            value: format!("D = {outlet}, α = {angle}"),
            range: e.to_string(),
        })?;
        for replica in 0..reps {
            let seed = if scene.shared {
                shared_seed(m.seed, s.container, replica)
            } else {
                realisation_seed(m.seed, s.container, outlet, angle, replica)
            };
            let mut protocol = scene.protocol.in_si(scene.grains, scene.end, d, seed);
            protocol.stop_at_window = scene.stop_at_window;
            if replica == 0 {
                check_derived(&protocol, &scene.material, scene.width).map_err(
                    |(what, value, range)| ManifestError::Value {
                        file: self.path.clone(),
                        field: match variant {
                            Some(v) => format!(
                                "tiers.{tier} with variant `{}` on systems[{k}]: {what}",
                                v.name
                            ),
                            None => format!("tiers.{tier} on systems[{k}]: {what}"),
                        },
                        value,
                        range,
                    },
                )?;
            }
            let start = match v.paired {
                Some(true) => Some(Box::new(
                    reference_packing(planned, s.container, outlet, angle, replica).ok_or_else(
                        || ManifestError::Value {
                            file: self.path.clone(),
                            field: format!("variants `{}` (paired) on systems[{k}]", v.name),
                            value: format!("D = {outlet}, α = {angle}, replica {replica}"),
                            range: format!(
                                "a replica the reference runs in tier `{tier}` (a paired \
                                 variant starts from the reference replica's packing)"
                            ),
                        },
                    )?,
                )),
                _ => None,
            };
            planned.push(RealisationSpec {
                index: planned.len(),
                container: s.container,
                outlet_d: outlet,
                angle_deg: angle,
                replica,
                cell: cell.clone(),
                protocol,
                profiles: (replica as i64) < frames.profile_realisations,
                mcap: (replica as i64) < frames.mcap_realisations,
                material: scene.material,
                variant: variant.map(|v| v.name.clone()),
                start,
            });
        }
        Ok(())
    }
}

/// What `variant` (None: the reference) runs in tier `t`: the tier's and its overrides,
/// then its factors.
fn scene(m: &Manifest, t: &Tier, variant: Option<&Variant>) -> Scene {
    let v = variant.cloned().unwrap_or_default();
    let (vp, vc) = m.values(t, variant);
    let scale = v.grains_factor.unwrap_or(1.0) * v.width_factor.unwrap_or(1.0);
    let grains = (vp.grains as Real * scale).round() as usize;
    let end = (vp.end_count as Real * scale).round() as usize;
    let width = vc.width_d * v.width_factor.unwrap_or(1.0);
    let mut vp = vp;
    if v.set.kinetic_energy.is_none() {
        // Per grain, as the factors scale the grains.
        vp.kinetic_energy = per_grain(vp.kinetic_energy, vp.grains, grains as Real);
    }
    let material = varied_material(&m.material, &v);
    let shared = v
        .shared_packings
        .or(t.shared_packings)
        .unwrap_or(m.shared_packings);
    let stop_at_window = v.stop_at_window.unwrap_or(false);
    Scene {
        protocol: vp,
        grains,
        end,
        width,
        material,
        shared,
        stop_at_window,
    }
}

/// The material of variant `v`: Young's modulus times its factor (every elastic wall
/// material's too, so that the walls stay as much stiffer than the grains), and its
/// friction for grains and walls alike.
fn varied_material(m: &Material, v: &Variant) -> Material {
    let mut material = *m;
    let factor = v.young_factor.unwrap_or(1.0);
    material.young *= factor;
    if let Some(mu) = v.friction {
        material.friction = mu;
    }
    for w in material.wall_materials_mut() {
        if let Elasticity::Elastic { young, .. } = &mut w.elasticity {
            *young *= factor;
        }
        if let Some(mu) = v.friction {
            w.friction = mu;
        }
    }
    material
}

/// "field: paper value → tier value" for every value tier `t` (with `frames`, its
/// frames) changed: its overrides, common random numbers, the frames, then each
/// system's outlets, angles and realisations.
fn reductions(m: &Manifest, t: &Tier, frames: &FrameSpec) -> Vec<String> {
    let p = &m.protocol;
    let (tp, tc) = m.values(t, None);
    let mut reductions = Overrides::changes((p, &m.cell), (&tp, &tc));
    if let Some(shared) = t.shared_packings.filter(|&s| s != m.shared_packings) {
        reductions.push(format!(
            "one packing per replica for every silo system (common random numbers): {} → {}",
            if m.shared_packings { "yes" } else { "no" },
            if shared { "yes" } else { "no" }
        ));
    }
    let mut note = |field: &str, paper: String, tier: String| {
        if paper != tier {
            reductions.push(format!("{field}: {paper} → {tier}"));
        }
    };
    for (what, paper, tier) in [
        ("frames", m.frames.count, frames.count),
        ("frames skipped", m.frames.skip, frames.skip),
        (
            "realisations with profiles",
            m.frames.profile_realisations,
            frames.profile_realisations,
        ),
    ] {
        note(what, paper.to_string(), tier.to_string());
    }
    for (k, s) in m.systems.iter().enumerate() {
        let Some((outlets, angles, reps)) = selection(t, None, k, s) else {
            continue;
        };
        let reps = reps as u32;
        let fmt = |v: &[Real]| format!("{v:?}");
        note(
            &format!("systems[{k}] outlets (d)"),
            fmt(&s.outlets_d),
            fmt(&outlets),
        );
        note(
            &format!("systems[{k}] angles (°)"),
            fmt(&s.angles_deg),
            fmt(&angles),
        );
        note(
            &format!("systems[{k}] realisations per system"),
            s.realisations.to_string(),
            reps.to_string(),
        );
    }
    reductions
}
