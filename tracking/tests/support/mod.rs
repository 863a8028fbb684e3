//! Test support shared by the tracking integration tests.
pub mod model;
