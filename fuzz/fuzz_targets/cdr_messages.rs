//! Each message's CDR decoder (`corrmon::msg::decode`): the first byte picks the type
//! (AccelChunk, TrackPosition, CorrugationAlert, SectionSpectrum, DiagnosticArray), the rest
//! is the message with its encapsulation header. What decodes must encode again, and the
//! re-encoding must decode to a message that encodes to the same bytes (a fixed point).
#![no_main]

use corrmon::msg::{
    decode, encode, AccelChunk, CorrugationAlert, DiagnosticArray, SectionSpectrum, TrackPosition,
};
use serde::{de::DeserializeOwned, Serialize};

fn check<T: Serialize + DeserializeOwned>(bytes: &[u8]) {
    let Ok(msg) = decode::<T>(bytes) else {
        return;
    };
    let once = encode(&msg).expect("a decoded message encodes");
    let again: T = decode(&once).expect("a re-encoded message decodes");
    assert_eq!(
        encode(&again).expect("encodes"),
        once,
        "re-encoding is not stable"
    );
}

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    let Some((&which, bytes)) = data.split_first() else {
        return;
    };
    match which % 5 {
        0 => check::<AccelChunk>(bytes),
        1 => check::<TrackPosition>(bytes),
        2 => check::<CorrugationAlert>(bytes),
        3 => check::<SectionSpectrum>(bytes),
        _ => check::<DiagnosticArray>(bytes),
    }
});
