//! The physics: the state, the contact law, the walls, the neighbour list and the
//! step. Nothing here reads a manifest or writes a file.
//!
//! | file | owns | must not |
//! |---|---|---|
//! | [`scene`] | the state a step changes, exactly what [`scene::Scene::state_hash`] hashes, and its setters | run a stage itself |
//! | [`particles`] | the grains, struct-of-arrays; compaction and permutation | know about contacts |
//! | [`material`] | material constants and the law's constants derived once | |
//! | [`contact`] | the Hertz–Mindlin law (written once), wall springs, the worst overlap | loop over contacts |
//! | [`kernel`] | the law over a batch of contacts, in vector registers | change an operation of the law |
//! | [`geometry`] | walls as exact planes and profiles, the cell; the periodic wrap ([`geometry::periodic`], in one form) | |
//! | [`grid`] | the Verlet pair list and its springs | compute forces |
//! | [`integrate`] | velocity Verlet's kick and drift, each written once | compute forces |
//! | [`pipeline`] | the stage order of a step, in one function; the guard, tested once; where the closing kick goes, decided once | hold state of its own; run a grain stage itself |
//! | [`executor`] | who runs the grain stages (drift, contacts, kick): one by one, or in parts | decide the stage order |
//! | [`one_by_one`] | the contact stage one contact at a time | |
//! | [`parts`] | the step of equal grains cut into parts for threads | decide the stage order; test the guard |
//! | [`slots`] | which slot holds which grain: removal and renumbering into spatial order | compute forces; change a surviving grain's state |
//! | [`staging`] | batching contacts into the kernel and adding its results to the grains | |
//! | [`simd`] | the AVX-512 and AVX2 staging intrinsics (the same operations as [`staging`]) | run a path where [`isa`] does not report its instruction set |
//! | [`isa`] | which instruction sets this processor has; compiling a loop for each | |
//! | [`team`] | the thread team | know about grains |
//! | [`timers`] | per-stage wall time for `silo peer-run --profile`, indexed by [`timers::Stage`] | change a bit |
//! | [`workspace`] | what a step uses but does not hash: scratch, the parts and their threads | hold state that is hashed |

pub mod contact;
pub mod executor;
pub mod geometry;
pub mod grid;
pub mod integrate;
pub mod isa;
pub mod kernel;
pub mod material;
pub mod one_by_one;
pub mod particles;
pub mod parts;
pub mod pipeline;
pub mod scene;
pub mod simd;
pub mod slots;
pub mod staging;
pub mod team;
pub mod timers;
pub mod workspace;

/// The periodic wrap lives with the geometry; `engine::periodic` stays its path.
pub use geometry::periodic;
