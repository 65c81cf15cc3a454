//! How a protocol kind is defined: `protocol_kind!` makes, from one list of a kind's keys, the block of
//! the campaign file (its grid: serde, the JSON Schema and its descriptions), the job it expands to (one
//! value per key), the axes its lists give ([`crate::axes`]), the job at one choice of them, and the
//! job's parameters (the `key=value` pairs of its canonical text and id, [`Parameters`]). The kinds
//! themselves are [`crate::kinds`].
//!
//! A key is marked by its shape, which says what it is in the grid, in the job and in the parameters:
//!
//! | shape | in the grid | in the job | parameter |
//! |---|---|---|---|
//! | `sweep(Setting)` | `OneOrMany<f64>`, required | `f64`, the choice's value | real |
//! | `sweep_or_derived(Setting)` | `Option<OneOrMany<f64>>` | `f64`, the choice's value (\*) | real |
//! | `optional_sweep(Setting)` | `Option<OneOrMany<f64>>` | `Option<f64>` | real, absent with the list |
//! | `single(T)` | `T`, required | `T` | by [`Parameter`] |
//! | `optional(T)` | `Option<T>` | `Option<T>` | by [`Parameter`], absent when `None` |
//!
//! (\*) where the list is left out, the kind's hand-written keys set the value in the choice
//! ([`Choice::with`](crate::axes::Choice::with)): a ramp's `final_strain_per_mu` times the friction.
//!
//! A list is an axis of the block's grid, named by its [`Setting`] (the names `pair`
//! takes): every combination of the axes' values (or the zipped ones) is a job. Every block has
//! `packings` and `pair`, every job `packing` (the id of its packing) and `precision`; keys that are no
//! plain list or value (a law, a time-step rule of four keys, snapshots) are written by hand in the
//! definition's `grid` and `job` sections, and their parameters in its `parameters` section. A key's doc
//! comment is its description in the schema and the doc of both fields.
//!
//! What the generated code needs in scope where the macro is used: `Serialize`, `Deserialize`,
//! `JsonSchema`, `OneOrMany`, `PackingChoice`, `Setting`, `Precision`, `Axis`, `Choice`, `Parameters`,
//! `Parameter`.

use crate::axes::Axis;
use crate::grid::{PackingChoice, Precision, Setting};
use rodpack_store::Value;
use std::collections::BTreeMap;

/// What every protocol block has, whatever its kind (each kind's by `protocol_kind!`).
pub trait ProtocolBlock {
    /// The packings the block runs from (`None`: every packing).
    fn packings(&self) -> Option<&PackingChoice>;
    /// The settings the block zips (empty: every setting multiplies).
    fn pair(&self) -> &[Setting];
    /// The axes of the block's own lists, in the order of its keys (the law's come before them).
    fn axes_of_keys(&self) -> Vec<Axis>;
}

/// A job's parameters as they are written: the canonical text, the index's columns, the job file.
#[derive(Default)]
pub struct Parameters(pub(crate) BTreeMap<String, Value>);

impl Parameters {
    pub fn real(&mut self, key: &str, v: f64) -> &mut Self {
        self.0.insert(key.to_string(), Value::Real(v));
        self
    }
    pub fn whole(&mut self, key: &str, v: u64) -> &mut Self {
        self.0.insert(key.to_string(), Value::Int(v));
        self
    }
    pub fn text(&mut self, key: &str, v: impl Into<String>) -> &mut Self {
        self.0.insert(key.to_string(), Value::Text(v.into()));
        self
    }
    pub fn precision(&mut self, p: Precision) -> &mut Self {
        self.text("precision", format!("{p:?}").to_lowercase())
    }
    /// Every coefficient of a shear job's law is a parameter of its own.
    pub fn law(&mut self, law: &rodpack_engine::contact::ContactParameters) -> &mut Self {
        self.real("k_n", law.k_n).real("k_t", law.k_t).real("c_n", law.c_n).real("c_t", law.c_t).real("mu", law.mu)
    }
}

/// A job's value of a key, as the parameter (or parameters) of that key.
pub trait Parameter {
    fn write(&self, key: &str, p: &mut Parameters);
}

impl Parameter for f64 {
    fn write(&self, key: &str, p: &mut Parameters) {
        p.real(key, *self);
    }
}

impl Parameter for u32 {
    fn write(&self, key: &str, p: &mut Parameters) {
        p.whole(key, *self as u64);
    }
}

/// A window `[lo, hi]`, as `{key}_lo` and `{key}_hi` (`modulus_window_lo`, `modulus_window_hi`).
impl Parameter for [f64; 2] {
    fn write(&self, key: &str, p: &mut Parameters) {
        p.real(&format!("{key}_lo"), self[0]).real(&format!("{key}_hi"), self[1]);
    }
}

/// Absent at `None`: a key added after the first stores leaves their jobs' ids as they were.
impl<T: Parameter> Parameter for Option<T> {
    fn write(&self, key: &str, p: &mut Parameters) {
        if let Some(v) = self {
            v.write(key, p);
        }
    }
}

/// One protocol kind: its block (`$Grid`), its job (`$Job`) and what joins them. See the module page for
/// the shapes of the keys; [`crate::kinds`] for the kinds.
///
/// ```text
/// protocol_kind! {
///     /// `kind: oscillate`: ... (the block's doc, its description in the schema)
///     grid OscillateGrid;
///     /// An oscillation from the packing `packing`. (the job's doc)
///     job OscillateJob;
///     grid { /* fields of the block written by hand, with their serde attributes */ }
///     job { /* fields of the job written by hand */ }
///     keys {
///         /// Strain amplitudes `gamma_0`.
///         amplitude: sweep(Amplitude),
///         cycles: single(u32),
///     }
///     parameters(job, p) { /* the parameters of the fields written by hand */ }
/// }
/// ```
///
/// It makes `$Grid`'s [`ProtocolBlock`] (its `packings`, `pair` and the axes of its lists, in the order of
/// the keys), `$Grid::job` (the job at one choice, given `packing`, `precision` and the job's hand-written
/// fields, in their order) and `$Job::write_parameters`.
macro_rules! protocol_kind {
    (
        $(#[$grid_meta:meta])*
        grid $Grid:ident;
        $(#[$job_meta:meta])*
        job $Job:ident;
        grid { $($own_grid:tt)* }
        job { $( $(#[$oj_meta:meta])* $oj:ident : $oj_ty:ty, )* }
        keys { $( $(#[$k_meta:meta])* $k:ident : $shape:ident ( $($arg:tt)* ), )* }
        parameters($this:ident, $p:ident) $own_parameters:block
    ) => {
        protocol_kind!(@grid [$(#[$grid_meta])*] $Grid
            [
                /// The packings this block runs from (default: every packing); see [`PackingChoice`].
                #[serde(default, skip_serializing_if = "Option::is_none")]
                pub packings: Option<PackingChoice>,
                /// Settings whose lists are zipped instead of multiplied, the i-th value of each going together
                /// (`[mu, strain_rate]`: a rate per friction); see [`Setting`].
                #[serde(default, skip_serializing_if = "Option::is_none")]
                pub pair: Option<Vec<Setting>>,
                $($own_grid)*
            ]
            $( $(#[$k_meta])* $k : $shape ( $($arg)* ), )*
        );

        $(#[$job_meta])*
        #[derive(Clone, Debug, PartialEq)]
        pub struct $Job {
            /// The id of the packing the job starts from.
            pub packing: String,
            pub precision: Precision,
            $( $(#[$oj_meta])* pub $oj: $oj_ty, )*
            $( $(#[$k_meta])* pub $k: protocol_kind!(@job_type $shape ( $($arg)* )), )*
        }

        impl $crate::kind::ProtocolBlock for $Grid {
            fn packings(&self) -> Option<&PackingChoice> {
                self.packings.as_ref()
            }
            fn pair(&self) -> &[Setting] {
                self.pair.as_deref().unwrap_or_default()
            }
            fn axes_of_keys(&self) -> Vec<Axis> {
                #[allow(unused_mut)]
                let mut axes = Vec::new();
                $( protocol_kind!(@axis axes self $k $shape ( $($arg)* )); )*
                axes
            }
        }

        impl $Grid {
            /// The job of this block at `choice` (one value of every axis), from `packing` (its id).
            #[allow(clippy::too_many_arguments)]
            pub fn job(&self, choice: &Choice, packing: String, precision: Precision, $( $oj: $oj_ty ),*) -> $Job {
                $Job { packing, precision, $( $oj, )* $( $k: protocol_kind!(@job_value self choice $k $shape ( $($arg)* )), )* }
            }
        }

        impl $Job {
            /// The job's parameters: `packing`, `precision`, every key, then those of the fields written by hand.
            pub fn write_parameters(&self, $p: &mut Parameters) {
                $p.text("packing", self.packing.clone()).precision(self.precision);
                $( Parameter::write(&self.$k, stringify!($k), $p); )*
                let $this = self;
                $own_parameters
            }
        }
    };

    // the block's struct, its fields gathered key by key with the serde attributes of their shapes
    (@grid [$($meta:tt)*] $Grid:ident [$($fields:tt)*]) => {
        $($meta)*
        #[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
        #[serde(deny_unknown_fields)]
        pub struct $Grid { $($fields)* }
    };
    (@grid $meta:tt $Grid:ident [$($fields:tt)*] $(#[$m:meta])* $k:ident : sweep ($s:ident), $($rest:tt)*) => {
        protocol_kind!(@grid $meta $Grid [$($fields)* $(#[$m])* pub $k: OneOrMany<f64>,] $($rest)*);
    };
    (@grid $meta:tt $Grid:ident [$($fields:tt)*] $(#[$m:meta])* $k:ident : single ($t:ty), $($rest:tt)*) => {
        protocol_kind!(@grid $meta $Grid [$($fields)* $(#[$m])* pub $k: $t,] $($rest)*);
    };
    (@grid $meta:tt $Grid:ident [$($fields:tt)*] $(#[$m:meta])* $k:ident : optional ($t:ty), $($rest:tt)*) => {
        protocol_kind!(@grid $meta $Grid [
            $($fields)* $(#[$m])* #[serde(default, skip_serializing_if = "Option::is_none")] pub $k: Option<$t>,
        ] $($rest)*);
    };
    (@grid $meta:tt $Grid:ident [$($fields:tt)*] $(#[$m:meta])* $k:ident : sweep_or_derived ($s:ident), $($rest:tt)*) => {
        protocol_kind!(@grid $meta $Grid [$($fields)*] $(#[$m])* $k: optional (OneOrMany<f64>), $($rest)*);
    };
    (@grid $meta:tt $Grid:ident [$($fields:tt)*] $(#[$m:meta])* $k:ident : optional_sweep ($s:ident), $($rest:tt)*) => {
        protocol_kind!(@grid $meta $Grid [$($fields)*] $(#[$m])* $k: optional (OneOrMany<f64>), $($rest)*);
    };

    // a key's type in the job
    (@job_type sweep ($s:ident)) => { f64 };
    (@job_type sweep_or_derived ($s:ident)) => { f64 };
    (@job_type optional_sweep ($s:ident)) => { Option<f64> };
    (@job_type single ($t:ty)) => { $t };
    (@job_type optional ($t:ty)) => { Option<$t> };

    // a key's axis, if it is a list
    (@axis $axes:ident $grid:ident $k:ident sweep ($s:ident)) => {
        $axes.push(Axis { setting: Setting::$s, values: $grid.$k.values() })
    };
    (@axis $axes:ident $grid:ident $k:ident sweep_or_derived ($s:ident)) => {
        $axes.extend($grid.$k.as_ref().map(|v| Axis { setting: Setting::$s, values: v.values() }))
    };
    (@axis $axes:ident $grid:ident $k:ident optional_sweep ($s:ident)) => {
        $axes.extend($grid.$k.as_ref().map(|v| Axis { setting: Setting::$s, values: v.values() }))
    };
    (@axis $axes:ident $grid:ident $k:ident $other:ident ($($t:tt)*)) => {};

    // a key's value in the job at one choice
    (@job_value $grid:ident $choice:ident $k:ident sweep ($s:ident)) => {
        $choice.get(Setting::$s).expect(concat!("a choice of every axis (", stringify!($k), ")"))
    };
    (@job_value $grid:ident $choice:ident $k:ident sweep_or_derived ($s:ident)) => {
        $choice.get(Setting::$s).expect(concat!("a choice of every axis or its derived value (", stringify!($k), ")"))
    };
    (@job_value $grid:ident $choice:ident $k:ident optional_sweep ($s:ident)) => {
        $choice.get(Setting::$s)
    };
    (@job_value $grid:ident $choice:ident $k:ident $other:ident ($($t:tt)*)) => {
        $grid.$k.clone()
    };
}

pub(crate) use protocol_kind;
