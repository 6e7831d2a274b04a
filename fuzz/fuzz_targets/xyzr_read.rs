//! Packing reader: any bytes that are UTF-8 go through `saxum_core::specimen::parse_xyzr`
//! (the text part of `read_xyzr`). The property: no panic; a packing read has at least two
//! spheres, finite centres and positive finite radii; every error names the file.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    match saxum_core::specimen::parse_xyzr(text, "fuzz.xyzr") {
        Ok(s) => {
            assert!(s.len() >= 2);
            assert!(s.radii.iter().all(|r| r.is_finite() && *r > 0.0));
            assert!(s.centers.iter().all(|c| c.iter().all(|x| x.is_finite())));
        }
        Err(e) => assert!(e.to_string().contains("fuzz.xyzr"), "{e}"),
    }
});
