//! What a tier or a variant may set: one list of protocol and cell values, read from
//! the same flat RON struct as the section's own fields.
//!
//! A tier writes `grains: 600` beside `description`, a variant `dt_fraction: 0.2`
//! beside `name`; both hold the value in one [`Overrides`]. Each value is declared once,
//! in [`overrides!`]'s list below: the field, its type, the section of the manifest it
//! replaces and its words in [`crate::manifest::Plan::reductions`]. Serde's `flatten`
//! cannot do this here (RON then reads the struct as a map, `{"grains": 600}`, and
//! buffering would lose the line of a bad value), so [`sections!`] writes the
//! `Deserialize` of a section by hand: its own fields first, then the overrides, then
//! "unknown field" with every allowed name; positions and messages stay RON's.

use super::{CellSpec, ProtocolSpec};
use crate::math::Real;
use serde::de::{self, MapAccess, Visitor};
use serde::{Deserialize, Deserializer, Serialize};
use std::sync::OnceLock;

/// A field name as RON gives it: an identifier.
struct Key(String);

impl<'de> Deserialize<'de> for Key {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl Visitor<'_> for V {
            type Value = Key;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("a field name")
            }
            fn visit_str<E: de::Error>(self, s: &str) -> Result<Key, E> {
                Ok(Key(s.to_string()))
            }
        }
        d.deserialize_identifier(V)
    }
}

/// The kinetic-energy threshold `energy` (J) meant for `grains` grains, for `to` grains.
pub fn per_grain(energy: Real, grains: i64, to: Real) -> Real {
    if to == grains as Real {
        energy
    } else {
        energy * to / grains as Real
    }
}

/// A value as the reductions show it: a real to 12 significant digits (a threshold
/// scaled per grain, 1e-3 × 900 / 6000, reads 0.00015), an integer as it is.
trait Shown {
    fn shown(&self) -> String;
}

impl Shown for i64 {
    fn shown(&self) -> String {
        self.to_string()
    }
}

impl Shown for Real {
    fn shown(&self) -> String {
        let rounded: Real = format!("{self:.11e}").parse().unwrap_or(*self);
        rounded.to_string()
    }
}

/// Declares [`Overrides`]: each line is `field: type => section "words"`, where
/// `section` (`protocol` or `cell`) is the manifest section whose same-named field it
/// replaces.
macro_rules! overrides {
    ($( $(#[doc = $doc:literal])* $field:ident: $ty:ident => $section:ident $words:literal, )*) => {
        /// Protocol and cell values a tier or a variant sets, in the manifest's units;
        /// `None` keeps the value it would otherwise have.
        #[derive(Clone, Debug, Default, PartialEq, Serialize)]
        pub struct Overrides {
            $( $(#[doc = $doc])* pub $field: Option<$ty>, )*
        }

        impl Overrides {
            /// The field names, in order.
            pub const FIELDS: &'static [&'static str] = &[$(stringify!($field)),*];

            /// Reads the value of field `key` when it is one of these (`Ok(false)`
            /// when it is not); a field given twice is an error.
            fn read<'de, A: MapAccess<'de>>(
                &mut self,
                key: &str,
                map: &mut A,
            ) -> Result<bool, A::Error> {
                match key {
                    $(stringify!($field) => {
                        if self.$field.is_some() {
                            return Err(de::Error::duplicate_field(stringify!($field)));
                        }
                        self.$field = Some(map.next_value()?);
                    })*
                    _ => return Ok(false),
                }
                Ok(true)
            }

            /// Writes every value set into `protocol` and `cell`. The kinetic-energy
            /// threshold is per grain (SPEC's 1e-3 J is for 6000 grains): when the
            /// grains change and the threshold is not set here, it follows them.
            pub fn apply(&self, protocol: &mut ProtocolSpec, cell: &mut CellSpec) {
                let (grains, energy) = (protocol.grains, protocol.kinetic_energy);
                let to = (protocol, cell);
                $(if let Some(v) = self.$field {
                    overrides!(@section to $section).$field = v;
                })*
                if self.kinetic_energy.is_none() && to.0.grains != grains {
                    to.0.kinetic_energy = per_grain(energy, grains, to.0.grains as Real);
                }
            }

            /// `words: before → after` for every value that differs between two
            /// (protocol, cell) pairs, in declaration order.
            pub fn changes(
                before: (&ProtocolSpec, &CellSpec),
                after: (&ProtocolSpec, &CellSpec),
            ) -> Vec<String> {
                let mut out = vec![];
                $({
                    let (b, a) = (
                        overrides!(@section before $section).$field,
                        overrides!(@section after $section).$field,
                    );
                    if b != a {
                        out.push(format!("{}: {} → {}", $words, b.shown(), a.shown()));
                    }
                })*
                out
            }

            /// The integer values set, by field name.
            pub fn integers(&self) -> Vec<(&'static str, i64)> {
                let mut out = vec![];
                $(overrides!(@integer out self $field $ty);)*
                out
            }

            /// The real values set, by field name.
            pub fn reals(&self) -> Vec<(&'static str, Real)> {
                let mut out = vec![];
                $(overrides!(@real out self $field $ty);)*
                out
            }
        }
    };
    (@section $pair:ident protocol) => { $pair.0 };
    (@section $pair:ident cell) => { $pair.1 };
    (@integer $out:ident $s:ident $field:ident i64) => {
        if let Some(v) = $s.$field { $out.push((stringify!($field), v)); }
    };
    (@integer $out:ident $s:ident $field:ident Real) => {};
    (@real $out:ident $s:ident $field:ident Real) => {
        if let Some(v) = $s.$field { $out.push((stringify!($field), v)); }
    };
    (@real $out:ident $s:ident $field:ident i64) => {};
}

overrides! {
    /// Grains poured.
    grains: i64 => protocol "grains poured",
    /// Finished when fewer grains than this remain.
    end_count: i64 => protocol "end count",
    /// Cell width (d).
    width_d: Real => cell "cell width (d)",
    /// Time step as a fraction of the Rayleigh time.
    dt_fraction: Real => protocol "time step (Rayleigh times)",
    /// Neighbour skin (d).
    skin_d: Real => protocol "neighbour skin (d)",
    /// Grains are removed this far below the lip (d).
    removal_depth_d: Real => protocol "removal depth (d)",
    /// Kinetic-energy threshold of settling and jamming (J), for these grains; left
    /// out, it follows the grains (per grain the same).
    kinetic_energy: Real => protocol "kinetic-energy threshold (J)",
    /// 99th-percentile grain speed allowed when settled, after landing (m/s).
    settle_speed: Real => protocol "settling speed (m/s)",
    /// Longest settling (s).
    settle_time_max: Real => protocol "longest settling (s)",
    /// Longest discharge (s).
    discharge_time_max: Real => protocol "longest discharge (s)",
}

/// Declares a manifest section that holds [`Overrides`] beside its own fields, with
/// its `Deserialize`: a field `name: Type` is required, `name: Type = default` may be
/// left out.
macro_rules! sections {
    ($(
        $(#[doc = $sdoc:literal])*
        pub struct $name:ident {
            $( $(#[doc = $doc:literal])* $field:ident: $ty:ty $(= $default:expr)?, )*
        }
    )*) => {$(
        $(#[doc = $sdoc])*
        #[derive(Clone, Debug, Default, PartialEq, Serialize)]
        pub struct $name {
            $( $(#[doc = $doc])* pub $field: $ty, )*
            /// The protocol and cell values it sets.
            pub set: Overrides,
        }

        impl<'de> Deserialize<'de> for $name {
            fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
                const OWN: &[&str] = &[$(stringify!($field)),*];
                /// Every field name, its own then the overrides'.
                fn fields() -> &'static [&'static str] {
                    static ALL: OnceLock<Vec<&'static str>> = OnceLock::new();
                    ALL.get_or_init(|| [OWN, Overrides::FIELDS].concat())
                }
                struct V;
                impl<'de> Visitor<'de> for V {
                    type Value = $name;
                    fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                        f.write_str(concat!("struct ", stringify!($name)))
                    }
                    fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<$name, A::Error> {
                        $(let mut $field: Option<$ty> = None;)*
                        let mut set = Overrides::default();
                        while let Some(Key(key)) = map.next_key()? {
                            match key.as_str() {
                                $(stringify!($field) => {
                                    if $field.is_some() {
                                        return Err(de::Error::duplicate_field(stringify!($field)));
                                    }
                                    $field = Some(map.next_value()?);
                                })*
                                other => {
                                    if !set.read(other, &mut map)? {
                                        return Err(de::Error::unknown_field(other, fields()));
                                    }
                                }
                            }
                        }
                        Ok($name {
                            $($field: match $field {
                                Some(v) => v,
                                None => sections!(@absent $field $($default)?),
                            },)*
                            set,
                        })
                    }
                }
                d.deserialize_struct(stringify!($name), fields(), V)
            }
        }
    )*};
    (@absent $field:ident) => { return Err(de::Error::missing_field(stringify!($field))) };
    (@absent $field:ident $default:expr) => { $default };
}

sections! {
    /// A tier: overrides of the paper values. Every field is optional.
    pub struct Tier {
        /// What the tier is for.
        description: String = String::new(),
        /// At most this many realisations per system.
        realisations: Option<i64> = None,
        /// Only these outlet widths (d), a subset of the systems'.
        outlets_d: Option<Vec<Real>> = None,
        /// Only these angles (degrees), a subset of the systems'.
        angles_deg: Option<Vec<Real>> = None,
        /// Frames recorded.
        frames: Option<i64> = None,
        /// Frames skipped at the start of the profiles.
        frames_skip: Option<i64> = None,
        /// Replicas per system with profiles.
        profile_realisations: Option<i64> = None,
        /// Replicas per system with MCAP files.
        mcap_realisations: Option<i64> = None,
        /// Only these variants (by name); every variant when absent.
        variants: Option<Vec<String>> = None,
        /// Common random numbers in this tier (see [`Variant::shared_packings`]): the
        /// reference's, and every variant's that does not set its own; the manifest's
        /// when absent.
        shared_packings: Option<bool> = None,
    }

    /// One knob turned away from the reference (the manifest's values after the tier's
    /// overrides). Every value field is optional; a variant sets one knob, sometimes
    /// two that belong together (the settling criteria). Its overrides replace the
    /// tier's values; its factors apply to them, so a variant means the same thing in
    /// every tier.
    pub struct Variant {
        /// Short name, the prefix of its file names: letters, digits, '_', '-' and '.'.
        name: String,
        /// The knob it turns: the chart's series (`"time step"`).
        knob: String,
        /// The knob's value in words, for tables (`"0.2 T_R"`).
        value: String,
        /// Only these systems (indices into `systems`); every system when absent.
        systems: Option<Vec<usize>> = None,
        /// This many realisations per system instead of the system's (more or fewer),
        /// at most the tier's where the tier sets a count.
        realisations: Option<i64> = None,
        /// Young's modulus times this; the time step follows, as a fixed fraction of
        /// the (longer) Rayleigh time.
        young_factor: Option<Real> = None,
        /// Grains poured and end count times this (rounded), at the same width.
        grains_factor: Option<Real> = None,
        /// Width times this, with grains and end count scaled alike: the same column
        /// height.
        width_factor: Option<Real> = None,
        /// Common random numbers: the pour's seed depends on the container and the
        /// replica only, not on D or α, so every silo system of one replica starts from
        /// the very same settled packing (the closed silo is the same flat box for every
        /// D and α).
        shared_packings: Option<bool> = None,
        /// Paired with the reference: each realisation starts from the settled packing
        /// of the reference's realisation of the same system and replica, so that the
        /// difference between the two comes from the discharge alone. Only for knobs
        /// that keep the scene and its settling (time step, Young's modulus, skin,
        /// removal depth, when the discharge stops); where the material changes, the
        /// packing is first re-settled at the variant's material and time step (the
        /// criteria of settling, counted from the change).
        paired: Option<bool> = None,
        /// Stop the discharge once the rate window has closed (more than 80% of the
        /// grains that leave before the end count have left), instead of at the end
        /// count: W is then the same as the full discharge's, bit for bit, for less
        /// cost; a jam after the window is not seen.
        stop_at_window: Option<bool> = None,
    }
}
