#![no_main]
//! A stability dataset: the input is split into meta.json, sequences.csv and features.csv at
//! the first two bytes 0xff.
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let mut parts = data.splitn(3, |&b| b == 0xff);
    let (Some(a), Some(b), Some(c)) = (parts.next(), parts.next(), parts.next()) else {
        return;
    };
    let text = |p: &[u8]| String::from_utf8_lossy(p).into_owned();
    let _ = grasplab::stability::dataset::Dataset::parse(std::path::Path::new("fuzz"), &text(a), &text(b), &text(c));
});
