//! What people look at: PNG plots, charts and self-contained HTML pages, drawn from the
//! analysis' typed results.
//!
//! | module | job |
//! |---|---|
//! | [`plot`] | the embedded font and PNG output |
//! | [`xyplot`] | one generic x–y chart, panels side by side |
//! | [`html`] | self-contained HTML pages, plots embedded |
//! | [`numbers`] | values with their errors' significant figures, never NaN |
//! | [`avalanche`] | the internal avalanches around the kink (the paper's Fig. 5) |
//! | [`flow`] | a simulation's u-field (quiver) and \|u\|² profile plots |
//! | [`trapping`] | a trapping analysis' plots and its distance-to-kink chart |
//! | [`segregation`] | time to trap against starting distance; the segregation map and index |
//! | [`compare`] | the comparison's verdict box, table and plots |
//! | [`demo`] | the demo's report.html |

pub mod avalanche;
pub mod compare;
pub mod demo;
pub mod drive_check;
pub mod flow;
pub mod html;
pub mod numbers;
pub mod plot;
pub mod segregation;
pub mod trapping;
pub mod xyplot;
