//! What people look at: PNG plots, charts and self-contained HTML pages, drawn from the
//! analysis' typed results.
//!
//! | module | job |
//! |---|---|
//! | [`plot`] | the embedded font and PNG output |
//! | [`xyplot`] | one generic x–y chart, panels side by side |
//! | [`html`] | self-contained HTML pages, plots embedded |
//! | [`numbers`] | values with their errors' significant figures, never NaN |
//! | [`flow`] | a simulation's u-field (quiver) and \|u\|² profile plots |
//! | [`trapping`] | a trapping analysis' plots and its distance-to-kink chart |
//! | [`compare`] | the comparison's verdict box, table and plots |
//! | [`demo`] | the demo's report.html |

pub mod compare;
pub mod demo;
pub mod drive_check;
pub mod flow;
pub mod html;
pub mod numbers;
pub mod plot;
pub mod trapping;
pub mod xyplot;
