//! Observables of a simulated layer, computed from grain positions alone (no engine
//! internals), so that they apply to any run: the kink detector ([`kinks`]).

pub mod kinks;
