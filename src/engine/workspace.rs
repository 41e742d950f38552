//! What a step uses but does not hash: scratch buffers, the parts and their threads,
//! the executor asked for and the stage timers. Nothing here changes a bit
//! of the state; a scene's clone gets a workspace of its own (empty buffers, the same
//! number of parts, threads started when it first steps).

use crate::engine::contact::WallSpring;
use crate::engine::particles::Scratch;
use crate::engine::parts::Parts;
use crate::engine::timers::StageTimes;

/// Which executor a scene asks for (see
/// [`Scene::set_one_by_one`](crate::engine::scene::Scene::set_one_by_one)).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Path {
    /// The batched law in parts, wherever the grains are of one size (the default).
    #[default]
    Batched,
    /// One contact at a time always: for tests that the two agree bit for bit.
    OneByOne,
}

/// The step's working memory (see the module docs).
#[derive(Debug, Default)]
pub struct Workspace {
    /// The one-contact path's new wall springs, swapped with the scene's.
    pub(crate) wall_springs_next: Vec<WallSpring>,
    /// Removal: each old slot's new one.
    pub(crate) new_slot: Vec<Option<u32>>,
    /// Scratch for the renumbering into spatial order: (row, cell, slot) keys, new slot
    /// → old slot, grains per (row, cell) box, the arrays' buffers.
    pub(crate) keys: Vec<(i64, i64, u32)>,
    pub(crate) order: Vec<u32>,
    pub(crate) boxes: Vec<u32>,
    pub(crate) scratch: Scratch,
    /// The batched step's parts and threads.
    pub(crate) parts: Parts,
    /// The executor asked for (see
    /// [`Scene::set_one_by_one`](crate::engine::scene::Scene::set_one_by_one)).
    pub(crate) path: Path,
    /// Wall time per stage of the step, when profiling; never hashed.
    pub(crate) profile: Option<Box<StageTimes>>,
}

impl Clone for Workspace {
    /// Empty buffers (they are scratch), as many parts (threads started when the clone
    /// first steps), the same path and timers.
    fn clone(&self) -> Self {
        Workspace {
            parts: self.parts.clone(),
            path: self.path,
            profile: self.profile.clone(),
            ..Workspace::default()
        }
    }
}
