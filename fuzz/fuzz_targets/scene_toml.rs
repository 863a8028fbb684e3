//! The scene loader on arbitrary text: parsing and resolving must return a value or a typed
//! error, never panic (a resolved scene must also hold only finite numbers).
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    if let Ok(file) = kinkseg_sim::scene::SceneFile::from_toml(text) {
        if let Ok(scene) = file.resolve() {
            assert!(scene.period().is_finite() && scene.period() > 0.0);
        }
    }
});
