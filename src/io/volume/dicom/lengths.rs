//! The lengths of a DICOM file's elements, checked before dicom-rs reads it.

/// Checks that every element's declared length fits in the file, before dicom-rs reads it:
/// dicom-rs allocates (and zeroes) a value's declared length, up to 4 GiB, before it finds the
/// file too short, so one corrupted length would cost gigabytes. Walks the elements of the file
/// meta group and of a little-endian data set (explicit or implicit VR) in order, sequences and
/// items inline and encapsulated pixel data's fragments by their lengths; a deflated or
/// big-endian data set is left to dicom-rs. Written here because no crate checks a file's
/// lengths without reading their values.
pub fn check_lengths(bytes: &[u8]) -> Result<(), String> {
    if bytes.len() < 132 || &bytes[128..132] != b"DICM" {
        return Err("not a DICOM file (no DICM after the 128-byte preamble)".into());
    }
    let u16_at = |at: usize| {
        bytes
            .get(at..at + 2)
            .map(|b| u16::from_le_bytes([b[0], b[1]]))
    };
    let u32_at = |at: usize| {
        bytes
            .get(at..at + 4)
            .map(|b| u32::from_le_bytes([b[0], b[1], b[2], b[3]]))
    };
    let long_vr = |vr: &[u8]| {
        matches!(
            vr,
            b"OB"
                | b"OD"
                | b"OF"
                | b"OL"
                | b"OV"
                | b"OW"
                | b"SQ"
                | b"SV"
                | b"UC"
                | b"UN"
                | b"UR"
                | b"UT"
                | b"UV"
        )
    };
    let known_vr = |vr: &[u8]| {
        long_vr(vr)
            || matches!(
                vr,
                b"AE"
                    | b"AS"
                    | b"AT"
                    | b"CS"
                    | b"DA"
                    | b"DS"
                    | b"DT"
                    | b"FD"
                    | b"FL"
                    | b"IS"
                    | b"LO"
                    | b"LT"
                    | b"PN"
                    | b"SH"
                    | b"SL"
                    | b"SS"
                    | b"ST"
                    | b"TM"
                    | b"UI"
                    | b"UL"
                    | b"US"
            )
    };
    let mut at = 132;
    let mut explicit = true;
    let mut in_fragments = false;
    while at < bytes.len() {
        let short = || format!("the file ends inside the element at byte {at}");
        let group = u16_at(at).ok_or_else(short)?;
        let element = u16_at(at + 2).ok_or_else(short)?;
        let (length, header) = if group == 0xFFFE {
            (u32_at(at + 4).ok_or_else(short)?, 8)
        } else if explicit || group == 0x0002 {
            let vr = bytes.get(at + 4..at + 6).ok_or_else(short)?;
            if !known_vr(vr) {
                return Err(format!(
                    "the element ({group:04X},{element:04X}) at byte {at} has no value \
                     representation DICOM knows ({:?})",
                    String::from_utf8_lossy(vr)
                ));
            }
            if long_vr(vr) {
                (u32_at(at + 8).ok_or_else(short)?, 12)
            } else {
                (u32::from(u16_at(at + 6).ok_or_else(short)?), 8)
            }
        } else {
            (u32_at(at + 4).ok_or_else(short)?, 8)
        };
        let body = at + header;
        let remaining = bytes.len().saturating_sub(body);
        let undefined = length == u32::MAX;
        if !undefined && length as usize > remaining {
            return Err(format!(
                "the element ({group:04X},{element:04X}) at byte {at} declares {length} bytes, \
                 but {remaining} remain in the file"
            ));
        }
        if group == 0x0002 && element == 0x0010 {
            let syntax = String::from_utf8_lossy(&bytes[body..body + length as usize]);
            let syntax = syntax.trim_end_matches(['\0', ' ']);
            match syntax {
                "1.2.840.10008.1.2" => explicit = false,
                "1.2.840.10008.1.2.1.99" | "1.2.840.10008.1.2.2" => return Ok(()),
                _ => {}
            }
        }
        at = match (group, element) {
            (0x7FE0, 0x0010) if undefined => {
                in_fragments = true;
                body
            }
            (0xFFFE, 0xE0DD) => {
                in_fragments = false;
                body
            }
            (0xFFFE, 0xE000) if in_fragments => body + length as usize,
            (0xFFFE, _) => body,
            _ if undefined => body,
            _ if explicit && bytes.get(at + 4..at + 6) == Some(b"SQ") => body,
            _ => body + length as usize,
        };
    }
    Ok(())
}
