//! The Δφ(t) program parser (`const:`, `step:`, `sine:`, `table:` without files): any text
//! parses or is refused; a parsed program gives finite phases at finite times.
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    if text.contains("table:") {
        return; // reads files: not fuzzed here
    }
    if let Ok(p) = kinkseg_sim::drive::DphiProgram::parse(text, None) {
        for t in [0.0, 0.5, 1.0, 10.0, 1e6] {
            assert!(p.phi(t).is_finite(), "{text:?} at t = {t}: {}", p.phi(t));
        }
    }
});
