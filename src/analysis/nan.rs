//! NaN in JSON summaries. serde_json writes a non-finite f64 as `null`; these read `null` back
//! as NaN, so that a summary round-trips. A *missing* key stays an error (the field has no
//! default), which is the point: a misspelt key must never become a silent NaN. The one
//! exception is a field added after summaries were written without it ([`missing`]).

use serde::{Deserialize, Deserializer};

/// The default of a field added to a summary after files were written without it: NaN (so
/// an older summary still reads, its new value unknown). Fields that were always there keep
/// no default.
pub fn missing() -> f64 {
    f64::NAN
}

/// Deserialises a number or `null` (→ NaN).
pub fn de<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
    Ok(Option::<f64>::deserialize(d)?.unwrap_or(f64::NAN))
}
