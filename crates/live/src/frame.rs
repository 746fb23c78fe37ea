//! MAVLink frames in and out of UDP datagrams.
//!
//! A datagram may hold several frames, MAVLink 2 (`0xFD`) or MAVLink 1 (`0xFE`), and anything
//! else (noise, a truncated frame, a frame of a dialect we do not know). Decoding scans for
//! frame starts and keeps every frame whose checksum is right; everything else is counted in
//! [`Damage`] and dropped, so that no datagram can stop the bridge. The message definitions,
//! their CRC_EXTRA bytes and the payload encodings are the `mavlink` crate's (common dialect);
//! the scan is here because the crate's readers resynchronise silently, and the bridge must
//! count what it drops.

use mavlink::dialects::common::MavMessage;
use mavlink::{MAVLinkV2MessageRaw, MavHeader, MavlinkVersion, Message};

/// MAVLink 2 frame start.
const STX_V2: u8 = 0xFD;
/// MAVLink 1 frame start.
const STX_V1: u8 = 0xFE;
/// MAVLink 2: STX, length, incompat flags, compat flags, sequence, system, component, 3-byte id.
const HEADER_V2: usize = 10;
/// MAVLink 1: STX, length, sequence, system, component, 1-byte id.
const HEADER_V1: usize = 6;
/// The checksum after the payload.
const CHECKSUM: usize = 2;
/// A signed MAVLink 2 frame carries a 13-byte signature after the checksum.
const SIGNATURE: usize = 13;
/// The only incompatibility flag the bridge understands: the frame is signed (the signature is
/// skipped, not checked: the bridge does not use signing).
const IFLAG_SIGNED: u8 = 0x01;

/// One frame with a good checksum and a payload the common dialect decodes.
#[derive(Debug, Clone)]
pub struct Frame {
    /// MAVLink 1 or 2.
    pub version: MavlinkVersion,
    /// The sender's system id.
    pub system_id: u8,
    /// The sender's component id.
    pub component_id: u8,
    /// The message.
    pub message: MavMessage,
}

/// What decoding dropped, by kind (running totals: [`decode_datagram`] adds to them).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Damage {
    /// Frames whose checksum did not match (or noise that looked like a frame start).
    pub crc_errors: u64,
    /// Frames of a message id the common dialect does not define (not checked: their CRC_EXTRA
    /// is unknown).
    pub unknown_messages: u64,
    /// Frames with a good checksum whose payload does not decode (an enum value out of range).
    pub undecodable: u64,
    /// Bytes outside any frame: noise, truncated frames, unsupported flags.
    pub stray_bytes: u64,
}

impl Damage {
    /// Whether nothing was dropped.
    pub fn is_clean(&self) -> bool {
        *self == Damage::default()
    }
}

/// Decodes every good frame of `datagram` into `frames`, counting what is dropped in `damage`.
pub fn decode_datagram(datagram: &[u8], frames: &mut Vec<Frame>, damage: &mut Damage) {
    let mut at = 0;
    while at < datagram.len() {
        let rest = &datagram[at..];
        let scanned = match rest[0] {
            STX_V2 => scan_v2(rest, frames, damage),
            STX_V1 => scan_v1(rest, frames, damage),
            _ => None,
        };
        match scanned {
            Some(length) => at += length,
            None => {
                damage.stray_bytes += 1;
                at += 1;
            }
        }
    }
}

/// A MAVLink 2 frame at the start of `bytes`: its length if it is one (good, unknown or
/// undecodable), `None` to resynchronise one byte on.
fn scan_v2(bytes: &[u8], frames: &mut Vec<Frame>, damage: &mut Damage) -> Option<usize> {
    if bytes.len() < HEADER_V2 + CHECKSUM {
        return None;
    }
    let payload_len = usize::from(bytes[1]);
    let incompat = bytes[2];
    if incompat & !IFLAG_SIGNED != 0 {
        return None;
    }
    let signature = if incompat & IFLAG_SIGNED != 0 {
        SIGNATURE
    } else {
        0
    };
    let length = HEADER_V2 + payload_len + CHECKSUM + signature;
    if bytes.len() < length {
        return None;
    }
    let message_id = u32::from_le_bytes([bytes[7], bytes[8], bytes[9], 0]);
    let payload = &bytes[HEADER_V2..HEADER_V2 + payload_len];
    let checked = &bytes[1..HEADER_V2 + payload_len];
    let checksum = &bytes[HEADER_V2 + payload_len..HEADER_V2 + payload_len + CHECKSUM];
    accept(
        MavlinkVersion::V2,
        (bytes[5], bytes[6]),
        message_id,
        payload,
        checked,
        checksum,
        frames,
        damage,
    )
    .then_some(length)
}

/// A MAVLink 1 frame at the start of `bytes`, as [`scan_v2`].
fn scan_v1(bytes: &[u8], frames: &mut Vec<Frame>, damage: &mut Damage) -> Option<usize> {
    if bytes.len() < HEADER_V1 + CHECKSUM {
        return None;
    }
    let payload_len = usize::from(bytes[1]);
    let length = HEADER_V1 + payload_len + CHECKSUM;
    if bytes.len() < length {
        return None;
    }
    let payload = &bytes[HEADER_V1..HEADER_V1 + payload_len];
    let checked = &bytes[1..HEADER_V1 + payload_len];
    let checksum = &bytes[HEADER_V1 + payload_len..length];
    accept(
        MavlinkVersion::V1,
        (bytes[3], bytes[4]),
        u32::from(bytes[5]),
        payload,
        checked,
        checksum,
        frames,
        damage,
    )
    .then_some(length)
}

/// Checks and decodes one frame; false when the bytes are not a frame after all (a bad
/// checksum: scanning resumes one byte on, as the frame start may have been noise).
#[allow(clippy::too_many_arguments)]
fn accept(
    version: MavlinkVersion,
    (system_id, component_id): (u8, u8),
    message_id: u32,
    payload: &[u8],
    checked: &[u8],
    checksum: &[u8],
    frames: &mut Vec<Frame>,
    damage: &mut Damage,
) -> bool {
    if MavMessage::default_message_from_id(message_id).is_none() {
        damage.unknown_messages += 1;
        return true;
    }
    let expected = mavlink::calculate_crc(checked, MavMessage::extra_crc(message_id));
    if u16::from_le_bytes([checksum[0], checksum[1]]) != expected {
        damage.crc_errors += 1;
        return false;
    }
    match MavMessage::parse(version, message_id, payload) {
        Ok(message) => frames.push(Frame {
            version,
            system_id,
            component_id,
            message,
        }),
        Err(_) => damage.undecodable += 1,
    }
    true
}

/// `message` as one MAVLink 2 frame from `system_id`/`component_id` with `sequence`.
pub fn encode(system_id: u8, component_id: u8, sequence: u8, message: &MavMessage) -> Vec<u8> {
    let mut raw = MAVLinkV2MessageRaw::new();
    raw.serialize_message(
        MavHeader {
            system_id: u32::from(system_id),
            component_id,
            sequence,
        },
        message,
    );
    raw.raw_bytes().to_vec()
}

#[cfg(test)]
mod tests {
    use super::*;
    use mavlink::dialects::common::{HEARTBEAT_DATA, MavAutopilot, MavModeFlag, MavState, MavType};

    fn heartbeat(status: MavState) -> MavMessage {
        MavMessage::HEARTBEAT(HEARTBEAT_DATA {
            custom_mode: 0,
            mavtype: MavType::MAV_TYPE_QUADROTOR,
            autopilot: MavAutopilot::MAV_AUTOPILOT_GENERIC,
            base_mode: MavModeFlag::empty(),
            system_status: status,
            mavlink_version: 3,
        })
    }

    fn decode(bytes: &[u8]) -> (Vec<Frame>, Damage) {
        let mut frames = Vec::new();
        let mut damage = Damage::default();
        decode_datagram(bytes, &mut frames, &mut damage);
        (frames, damage)
    }

    #[test]
    fn a_frame_round_trips_and_noise_around_it_is_counted() {
        let frame = encode(7, 1, 42, &heartbeat(MavState::MAV_STATE_ACTIVE));
        let (frames, damage) = decode(&frame);
        assert_eq!(frames.len(), 1);
        assert!(damage.is_clean());
        assert_eq!((frames[0].system_id, frames[0].component_id), (7, 1));
        assert!(matches!(frames[0].message, MavMessage::HEARTBEAT(_)));

        // Two frames and noise in one datagram: both frames, the noise counted byte by byte.
        let mut datagram = vec![1, 2, 3];
        datagram.extend(&frame);
        datagram.extend([9, 9]);
        datagram.extend(encode(8, 1, 0, &heartbeat(MavState::MAV_STATE_CRITICAL)));
        let (frames, damage) = decode(&datagram);
        assert_eq!(frames.len(), 2);
        assert_eq!(damage.stray_bytes, 5);
        assert_eq!(frames[1].system_id, 8);
    }

    #[test]
    fn a_corrupted_frame_is_a_crc_error_and_the_next_frame_still_decodes() {
        let mut bad = encode(7, 1, 0, &heartbeat(MavState::MAV_STATE_ACTIVE));
        let last = bad.len() - 3;
        bad[last] ^= 0x40; // a payload byte
        let good = encode(9, 1, 0, &heartbeat(MavState::MAV_STATE_ACTIVE));
        let datagram = [bad.as_slice(), good.as_slice()].concat();
        let (frames, damage) = decode(&datagram);
        assert_eq!(damage.crc_errors, 1);
        assert_eq!(frames.len(), 1);
        assert_eq!(frames[0].system_id, 9);
    }

    #[test]
    fn unknown_ids_truncation_and_bad_enums_are_counted_not_fatal() {
        // An id the common dialect lacks (ArduPilot's 11000-range ids are not in it).
        let mut unknown = encode(7, 1, 0, &heartbeat(MavState::MAV_STATE_ACTIVE));
        unknown[7..10].copy_from_slice(&[0xF8, 0x2A, 0x00]); // 11000
        let (frames, damage) = decode(&unknown);
        assert!(frames.is_empty());
        assert_eq!(damage.unknown_messages, 1);

        let whole = encode(7, 1, 0, &heartbeat(MavState::MAV_STATE_ACTIVE));
        let (frames, damage) = decode(&whole[..whole.len() - 1]);
        assert!(frames.is_empty());
        assert_eq!(damage.stray_bytes as usize, whole.len() - 1);

        // HEARTBEAT with system_status 200: a good checksum, an undecodable payload.
        let mut raw = MAVLinkV2MessageRaw::new();
        raw.serialize_message(
            MavHeader {
                system_id: 7,
                component_id: 1,
                sequence: 0,
            },
            &heartbeat(MavState::MAV_STATE_ACTIVE),
        );
        let mut bytes = raw.raw_bytes().to_vec();
        bytes[HEADER_V2 + 7] = 200; // system_status, after custom_mode (4), type, autopilot, base_mode
        let n = bytes.len();
        let crc = mavlink::calculate_crc(&bytes[1..n - 2], MavMessage::extra_crc(0));
        bytes[n - 2..].copy_from_slice(&crc.to_le_bytes());
        let (frames, damage) = decode(&bytes);
        assert!(frames.is_empty());
        assert_eq!(damage.undecodable, 1);

        let (frames, damage) = decode(&[0xFD; 300]);
        assert!(frames.is_empty());
        assert!(!damage.is_clean());
    }

    #[test]
    fn mavlink_1_frames_are_accepted() {
        let message = heartbeat(MavState::MAV_STATE_ACTIVE);
        let mut payload = [0u8; 255];
        let len = message.ser(MavlinkVersion::V1, &mut payload);
        let mut bytes = vec![STX_V1, len as u8, 5, 12, 1, 0];
        bytes.extend(&payload[..len]);
        let crc = mavlink::calculate_crc(&bytes[1..], MavMessage::extra_crc(0));
        bytes.extend(crc.to_le_bytes());
        let (frames, damage) = decode(&bytes);
        assert!(damage.is_clean(), "{damage:?}");
        assert_eq!(frames.len(), 1);
        assert_eq!(frames[0].version, MavlinkVersion::V1);
        assert_eq!(frames[0].system_id, 12);
    }
}
