//! ekfslam's studies: many runs of a lowered scenario, judged together. `mc` (Monte-Carlo consistency: M seeds in
//! parallel, per-step NEES/NIS against χ² bounds, a verdict), `compare` (several filters on the same seeds, side by
//! side), `sweep` (a study per point of a parameter grid), and `mc --shard` / `merge` (a study in slices, merged
//! byte for byte). Every run is the harness's ([`ekfslam_harness::runner`]); a study adds only the statistics.

pub mod compare;
pub mod mc;
pub mod sweep;
