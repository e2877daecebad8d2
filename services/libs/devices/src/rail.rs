//! The GPS power rail's file-backed stand-in (docs/devices.md "GPS power rail"): where no
//! GPIO chip is configured, the rail is a file holding `1` (on) or `0` (off) and a line feed,
//! written whole and renamed into place by acquisition, read by the device emulator.

/// The file's content for a rail state.
pub fn rail_text(on: bool) -> &'static str {
    if on { "1\n" } else { "0\n" }
}

/// The rail state a file's content gives: `0` or `1`, surrounding white space ignored;
/// anything else is `None`.
pub fn parse_rail(bytes: &[u8]) -> Option<bool> {
    match std::str::from_utf8(bytes).ok()?.trim() {
        "1" => Some(true),
        "0" => Some(false),
        _ => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_rail_file_round_trips() {
        for on in [false, true] {
            assert_eq!(parse_rail(rail_text(on).as_bytes()), Some(on));
        }
        assert_eq!(parse_rail(b"1"), Some(true));
        for bad in [&b""[..], b"2\n", b"on\n", b"\xff"] {
            assert_eq!(parse_rail(bad), None);
        }
    }
}
