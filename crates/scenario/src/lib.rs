//! ekfslam's scenarios: the TOML file (serde, unknown keys rejected) describing the world, the robot, its sensor, the
//! plan it follows, the filter's assumptions and what to record — or, instead of the simulated world, a recorded data
//! set — and its lowering into the [`RunConfig`] every command runs. Angles are degrees in files (`*_deg`) and
//! radians from the lowering on.
//!
//! The path of a scenario, one way: [`locate::scenario_source`] (a built-in name or a file) → [`load()`] (parse, apply
//! the overrides, validate, every problem located as `file:line:column` or the `--set` at fault) → [`lower::lower`]
//! → [`RunConfig`]. [`load_config`] does all of it once.
//!
//! - [`schema`]: the serde types, with every default (writing a parsed scenario back repeats the run exactly).
//! - [`mod@load`], [`error`], [`keys`]: reading and parsing, located problems, key paths in one spelling
//!   (`world.obstacles[0].radius`).
//! - [`overrides`]: `--set key.path=value` and the flags that set top-level keys.
//! - [`validate`]: the range and cross-field rules of the schema (the simulator's own rules applied to the values
//!   [`convert`] gives them).
//! - [`convert`]: the simulator's domain types from the schema's sections.
//! - [`lower`], [`config`]: the lowering and what it produces.
//! - [`builtins`]: the scenarios (and their data) shipped in the binary.

pub mod builtins;
pub mod config;
pub mod convert;
pub mod error;
pub mod keys;
pub mod load;
pub mod locate;
pub mod lower;
pub mod overrides;
pub mod schema;
pub mod validate;

pub use config::{
    AssumedSensorNoise, DataFile, FilterSetup, Follow, FreiburgSetup, OutputOptions, RunConfig,
    SimSetup, SourceConfig, UtiasSetup,
};
pub use error::{Problem, ScenarioError};
pub use load::{Base, ScenarioText, load};
pub use locate::{ConfigError, load_config, scenario_source};
pub use lower::LowerError;
pub use overrides::Override;
pub use schema::*;
