//! Outputs of a realisation: during its discharge, the recorders of the discharge's
//! one recorder interface (`setup`, `write`, `finish`, [`crate::protocol::Recorder`]):
//! the trajectory hasher, the velocity-profile accumulator and the MCAP and VTK writers; after it, its record (`realisations/<stem>.json`)
//! and the keys records and packings are found by; and the SHA256SUMS of a run folder.

mod key;
mod layout;
mod lock;
mod mcap;
mod outline;
mod profiles;
mod realisation;
mod recorder;
mod sums;
mod vtk;

pub use self::mcap::{
    speed_colour, McapRecorder, GRAINS_TOPIC, METADATA_NAME, REMAINING_TOPIC, STATE_SCHEMA,
    STATE_TOPIC, WALLS_TOPIC,
};
pub use crate::folder::{
    check_real_dir, check_writable_name, create_new, file_sha256, link_in, make_dirs, read_at_most,
    read_file, read_named_regular_at_most, read_regular_at_most, read_text, temporary_name,
    write_atomic, MAX_FOLDER_FILE_BYTES,
};
pub use crate::protocol::{Frame, Recorder};
pub use key::{packing_key, spec_sha256};
pub use layout::{
    column_height, contrast, foxglove_layout, hex_colour, BACKGROUND, COLUMN_PACKING,
};
pub use lock::{lock_folder, lock_for_run, lock_path, remove_orphans, FolderLock};
pub use outline::WallOutline;
pub use profiles::{Profiles, SLICES_D};
pub use realisation::{
    read_ledger, read_record, record_json, reject, tier_dir, write_ledger, write_realisation,
    Record,
};
pub use recorder::FrameHasher;
pub use sums::{
    bytes_sha256, is_inside, read_sums, verify_sums, verify_sums_with, write_sums, write_sums_of,
    SumsError, Verified,
};
pub use vtk::VtkRecorder;
