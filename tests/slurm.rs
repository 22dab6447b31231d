//! The Slurm job array for real: `scripts/slurm/test_local_slurm.sh` installs Debian's slurm-wlm if needed, starts
//! munged, slurmctld and slurmd for one node on 127.0.0.1, runs a 4-shard study as a job array with a dependent
//! merge, and compares the merged files with the unsharded study (`cmp`). It needs root and takes a minute or
//! more, so it is ignored by default and run by the full suite.

use crate::util::*;

#[test]
#[ignore = "full suite (EKFSLAM_FULL_TESTS=1 cargo test -- --include-ignored): needs root, installs and starts Slurm"]
fn a_slurm_job_array_of_shards_merges_into_the_unsharded_study() {
    let out = std::process::Command::new("bash")
        .arg(root().join("scripts/slurm/test_local_slurm.sh"))
        .arg(env!("CARGO_BIN_EXE_ekfslam"))
        .output()
        .expect("bash runs");
    let log = format!("{}{}", stdout(&out), stderr(&out));
    assert!(out.status.success(), "the Slurm test failed:\n{log}");
    assert!(log.contains("PASSED: 4 Slurm array tasks"), "{log}");
    for f in ["mc_summary.json", "mc_steps.csv", "mc_runs.csv"] {
        assert!(log.contains(&format!("same bytes: {f}")), "{log}");
    }
}
