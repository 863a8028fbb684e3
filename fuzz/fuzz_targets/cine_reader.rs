//! The Phantom .cine reader on arbitrary bytes: headers, tagged blocks, image offsets and the
//! first and last frames read or are refused with an error, never a panic or a huge allocation.
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let path = std::env::temp_dir().join(format!("kinkseg-fuzz-{}.cine", std::process::id()));
    if std::fs::write(&path, data).is_err() {
        return;
    }
    if let Ok(info) = kinkseg_tracking::frame_cine::read_cine_info(&path) {
        let n = info.offsets.len();
        if n > 0 {
            let _ = kinkseg_tracking::frame_cine::read_cine_frame(&path, &info, 0);
            let _ = kinkseg_tracking::frame_cine::read_cine_frame(&path, &info, n - 1);
        }
    }
});
