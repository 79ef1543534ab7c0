//! The released code's packets (4_model_remote_control.py): observations as text, actions as
//! 34 bytes. Decoding never panics: every malformed packet is a [`PacketError`].

use std::io::Write;
use thiserror::Error;

/// Values of one observation on the wire: the 18 current values (F_ext, F_in, twist). The
/// server pairs them with its own history.
pub const OBS_VALUES: usize = 18;
/// Values of one action (the feed-forward wrench).
pub const ACTION_VALUES: usize = 6;
/// Bytes of an action packet: `<6b6f4b` = 4 x 127, counter, 24, six f32 (little-endian), 4 x 126.
pub const ACTION_PACKET_LEN: usize = 34;
/// Room for one observation's text. `{:?}` of an f32 is at most 15 characters (`-1.1754944e-38`),
/// so 18 values with their separators take under 320 bytes.
pub const OBS_TEXT_MAX: usize = 512;
/// The datagram that empties the server's history (the released server's `end`).
pub const END: &[u8] = b"end";

const HEAD: u8 = 127;
const TAIL: u8 = 126;
const LENGTH_BYTE: u8 = 24;

/// Why a packet was refused.
#[derive(Clone, Debug, Error, PartialEq)]
pub enum PacketError {
    /// An action packet of the wrong size.
    #[error("action packet has {0} bytes, the protocol's has 34")]
    ActionLength(usize),
    /// The first four bytes are not 127.
    #[error("action packet header is {0:?}, expected [127, 127, 127, 127]")]
    Header([u8; 4]),
    /// The length byte is not 24.
    #[error("action packet length byte is {0}, expected 24")]
    LengthByte(u8),
    /// The last four bytes are not 126.
    #[error("action packet trailer is {0:?}, expected [126, 126, 126, 126]")]
    Trailer([u8; 4]),
    /// An action value is NaN or infinite.
    #[error("action value {axis} is {value} (not finite)")]
    ActionNonFinite {
        /// Axis 0..6.
        axis: usize,
        /// The value.
        value: f32,
    },
    /// An observation datagram that is not UTF-8 text.
    #[error("observation datagram is not UTF-8 text")]
    NotText,
    /// An observation value that does not parse as a number.
    #[error("observation value {index} (`{text}`) is not a number")]
    NotNumber {
        /// Position in the list.
        index: usize,
        /// The text, cut to 32 characters.
        text: String,
    },
    /// An observation value that is NaN or infinite.
    #[error("observation value {index} is not finite")]
    ObservationNonFinite {
        /// Position in the list.
        index: usize,
    },
    /// Fewer than 18 values.
    #[error("observation has {0} values, the protocol needs at least 18")]
    TooFew(usize),
    /// The observation's text did not fit its buffer.
    #[error("observation text exceeds {OBS_TEXT_MAX} bytes")]
    TextTooLong,
}

/// The 34 bytes of one action.
pub fn encode_action(counter: u8, action: &[f32; ACTION_VALUES]) -> [u8; ACTION_PACKET_LEN] {
    let mut b = [0u8; ACTION_PACKET_LEN];
    b[..4].fill(HEAD);
    b[4] = counter;
    b[5] = LENGTH_BYTE;
    for (chunk, v) in b[6..30].chunks_exact_mut(4).zip(action) {
        chunk.copy_from_slice(&v.to_le_bytes());
    }
    b[30..].fill(TAIL);
    b
}

/// The counter and action of an action packet; every field is checked.
pub fn decode_action(b: &[u8]) -> Result<(u8, [f32; ACTION_VALUES]), PacketError> {
    let b: &[u8; ACTION_PACKET_LEN] = b.try_into().map_err(|_| PacketError::ActionLength(b.len()))?;
    let four = |s: &[u8]| [s[0], s[1], s[2], s[3]];
    if b[..4] != [HEAD; 4] {
        return Err(PacketError::Header(four(&b[..4])));
    }
    if b[5] != LENGTH_BYTE {
        return Err(PacketError::LengthByte(b[5]));
    }
    if b[30..] != [TAIL; 4] {
        return Err(PacketError::Trailer(four(&b[30..])));
    }
    let mut a = [0f32; ACTION_VALUES];
    for (axis, (v, chunk)) in a.iter_mut().zip(b[6..30].chunks_exact(4)).enumerate() {
        *v = f32::from_le_bytes(four(chunk));
        if !v.is_finite() {
            return Err(PacketError::ActionNonFinite { axis, value: *v });
        }
    }
    Ok((b[4], a))
}

/// Writes `[v1, v2, ...]` into `out` and returns its length. Finite values only (the server
/// would refuse the rest); `{:?}` prints the shortest text that reads back as the same f32, so
/// the server sees exactly the values sent. Allocates nothing.
pub fn encode_observation(values: &[f32], out: &mut [u8; OBS_TEXT_MAX]) -> Result<usize, PacketError> {
    if values.len() < OBS_VALUES {
        return Err(PacketError::TooFew(values.len()));
    }
    if let Some(index) = values.iter().position(|v| !v.is_finite()) {
        return Err(PacketError::ObservationNonFinite { index });
    }
    let mut w: &mut [u8] = &mut out[..];
    let room = w.len();
    // Finite f32s in `{:?}` fit OBS_TEXT_MAX for 18 values (see there); a longer slice is cut
    // to the protocol's 18.
    let mut ok = w.write_all(b"[").is_ok();
    for (i, v) in values[..OBS_VALUES].iter().enumerate() {
        let sep = if i == 0 { "" } else { ", " };
        ok &= write!(w, "{sep}{v:?}").is_ok();
    }
    ok &= w.write_all(b"]").is_ok();
    let n = room - w.len();
    if !ok {
        // Not reached for finite f32s (at most 15 characters each); reported, never truncated.
        return Err(PacketError::TextTooLong);
    }
    Ok(n)
}

/// A datagram the server receives.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Datagram {
    /// An observation's 18 values (further values, which the released server also ignores, are
    /// dropped).
    Observation([f32; OBS_VALUES]),
    /// `end`: empty the history.
    End,
}

/// Reads an observation datagram: `[v1, ..., vn]` (brackets and spaces optional, n >= 18,
/// Python's float texts such as `1e-07` accepted) or `end`.
pub fn decode_observation(b: &[u8]) -> Result<Datagram, PacketError> {
    let text = std::str::from_utf8(b).map_err(|_| PacketError::NotText)?.trim();
    if text.as_bytes() == END {
        return Ok(Datagram::End);
    }
    let inner = text.strip_prefix('[').unwrap_or(text);
    let inner = inner.strip_suffix(']').unwrap_or(inner);
    let mut out = [0f32; OBS_VALUES];
    let mut n = 0;
    for (index, part) in inner.split(',').enumerate() {
        let part = part.trim();
        let v: f32 = part
            .parse()
            .map_err(|_| PacketError::NotNumber { index, text: part.chars().take(32).collect() })?;
        if !v.is_finite() {
            return Err(PacketError::ObservationNonFinite { index });
        }
        if let Some(slot) = out.get_mut(index) {
            *slot = v;
        }
        n += 1;
    }
    if n < OBS_VALUES {
        return Err(PacketError::TooFew(n));
    }
    Ok(Datagram::Observation(out))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_action_round_trips_and_has_the_released_layout() {
        let a = [1.5, -2.25, 8.0, 0.125, -0.0, 3.0e-7];
        let b = encode_action(9, &a);
        assert_eq!(&b[..6], &[127, 127, 127, 127, 9, 24]);
        assert_eq!(&b[30..], &[126; 4]);
        assert_eq!(&b[6..10], &1.5f32.to_le_bytes());
        assert_eq!(decode_action(&b), Ok((9, a)));
    }

    #[test]
    fn malformed_action_packets_are_refused() {
        let good = encode_action(0, &[1.0; 6]);
        assert_eq!(decode_action(&good[..33]), Err(PacketError::ActionLength(33)));
        assert_eq!(decode_action(&[]), Err(PacketError::ActionLength(0)));
        let mut long = good.to_vec();
        long.push(126);
        assert_eq!(decode_action(&long), Err(PacketError::ActionLength(35)));
        let mut b = good;
        b[2] = 0;
        assert_eq!(decode_action(&b), Err(PacketError::Header([127, 127, 0, 127])));
        let mut b = good;
        b[5] = 25;
        assert_eq!(decode_action(&b), Err(PacketError::LengthByte(25)));
        let mut b = good;
        b[33] = 127;
        assert_eq!(decode_action(&b), Err(PacketError::Trailer([126, 126, 126, 127])));
        let b = encode_action(0, &[0.0, 0.0, f32::NAN, 0.0, 0.0, 0.0]);
        assert!(matches!(decode_action(&b), Err(PacketError::ActionNonFinite { axis: 2, .. })));
    }

    #[test]
    fn an_observation_round_trips_exactly() {
        let v: [f32; 18] = std::array::from_fn(|i| (i as f32 - 7.3) * 0.1234567 * 10f32.powi(i as i32 - 9));
        let mut buf = [0u8; OBS_TEXT_MAX];
        let n = encode_observation(&v, &mut buf).expect("encodes");
        assert_eq!(buf[0], b'[');
        assert_eq!(buf[n - 1], b']');
        assert_eq!(decode_observation(&buf[..n]), Ok(Datagram::Observation(v)));
        // The extreme magnitudes of f32 fit the buffer.
        let v = [
            -f32::MIN_POSITIVE,
            f32::MIN,
            -1.0e-45,
            -1.1754942e-38,
            -3.4028235e38,
            -0.1234567,
            -9.876543e-12,
            -1.0,
            -2.0,
            -3.0,
            -4.0,
            -5.0,
            -6.0,
            -7.0,
            -8.0,
            -9.0,
            -10.0,
            -11.0,
        ];
        let n = encode_observation(&v, &mut buf).expect("extremes fit");
        assert_eq!(decode_observation(&buf[..n]), Ok(Datagram::Observation(v)));
    }

    #[test]
    fn python_style_observations_and_end_are_read() {
        let text = "[1e-07, -2.5, 3, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 17.0, 99.0]";
        let Ok(Datagram::Observation(v)) = decode_observation(text.as_bytes()) else {
            panic!("{text} is an observation");
        };
        assert_eq!((v[0], v[1], v[2], v[17]), (1e-7, -2.5, 3.0, 17.0));
        assert_eq!(decode_observation(b"end"), Ok(Datagram::End));
        assert_eq!(decode_observation(b" end\n"), Ok(Datagram::End));
    }

    #[test]
    fn malformed_observations_are_refused() {
        let seventeen = format!("[{}]", vec!["1.0"; 17].join(", "));
        assert_eq!(decode_observation(seventeen.as_bytes()), Err(PacketError::TooFew(17)));
        let bad = format!("[{}, x1]", vec!["1.0"; 17].join(", "));
        assert_eq!(
            decode_observation(bad.as_bytes()),
            Err(PacketError::NotNumber { index: 17, text: "x1".into() })
        );
        let nan = format!("[{}, nan]", vec!["1.0"; 17].join(", "));
        assert_eq!(decode_observation(nan.as_bytes()), Err(PacketError::ObservationNonFinite { index: 17 }));
        assert_eq!(decode_observation(&[0xff, 0xfe, b'1']), Err(PacketError::NotText));
        assert!(decode_observation(b"").is_err());
        assert!(decode_observation(b"[]").is_err());
        let mut buf = [0u8; OBS_TEXT_MAX];
        assert_eq!(encode_observation(&[1.0; 17], &mut buf), Err(PacketError::TooFew(17)));
        let mut v = [0.0f32; 18];
        v[4] = f32::INFINITY;
        assert_eq!(encode_observation(&v, &mut buf), Err(PacketError::ObservationNonFinite { index: 4 }));
    }
}
