//! Readers and writers for recorded SLAM logs.
