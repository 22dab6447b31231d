//! Rerun recorder.
