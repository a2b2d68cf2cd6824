//! Compressed pixel data, checked before dicom-rs decodes it. Which transfer syntaxes this
//! build decodes is dicom-rs's registry's word (`check_decodable`): with dicom-pixeldata's
//! "native" codecs, the uncompressed ones (implicit and explicit little endian, explicit big
//! endian, encapsulated uncompressed), deflate, RLE Lossless, and JPEG baseline, extended
//! (8-bit) and lossless (processes 14 and 14 SV1, up to 16 bits); not JPEG-LS, JPEG 2000 or
//! JPEG XL, whose codecs need C libraries.
//!
//! dicom-rs's RLE and JPEG decoders index their buffers by what a fragment declares (the RLE
//! header's segments, a JPEG frame header's size) and panic where a corrupted fragment
//! declares more than the image holds; `check_fragments` passes only what they read without
//! such a panic, and says what is wrong otherwise.

use dicom_dictionary_std::uids;
use dicom_encoding::TransferSyntaxIndex;
use dicom_transfer_syntax_registry::TransferSyntaxRegistry;

/// What to do with a series this build cannot decode.
const CONVERT: &str = "convert the series to uncompressed little endian first (gdcmconv --raw, \
                       or DCMTK's dcmdjpeg, dcmdjpls or dcmdrle), or save it as .nrrd from 3D \
                       Slicer";

/// The layout of one frame, as the image's attributes declare it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Layout {
    pub rows: usize,
    pub columns: usize,
    /// SamplesPerPixel.
    pub samples: usize,
    /// BitsAllocated.
    pub bits: usize,
}

/// Refuses a transfer syntax (its UID) whose pixel data this build cannot decode, with its
/// name and what to do instead. dicom-rs's registry says which it decodes: with
/// dicom-pixeldata's "native" codecs, the uncompressed syntaxes, deflate, RLE Lossless, and
/// JPEG baseline, extended (8-bit) and lossless (processes 14 and 14 SV1, up to 16 bits); not
/// JPEG-LS, JPEG 2000 or JPEG XL, whose codecs need C libraries.
pub fn check_decodable(uid: &str) -> Result<(), String> {
    let uid = uid.trim_end_matches(['\0', ' ']);
    match TransferSyntaxRegistry.get(uid) {
        Some(syntax) if syntax.can_decode_all() => Ok(()),
        Some(syntax) => Err(format!(
            "its pixel data is in the transfer syntax {} ({uid}), which angioscope does not \
             decode: {CONVERT}",
            syntax.name()
        )),
        None => Err(format!(
            "its transfer syntax {uid} is not one DICOM defines or dicom-rs knows: {CONVERT}"
        )),
    }
}

/// Checks the encapsulated pixel data `fragments` of transfer syntax `uid` for the decoder
/// dicom-rs runs on them: each RLE fragment's header and segments, each JPEG stream's frame
/// header (its size, components and precision must be the image's). Other syntaxes pass.
pub fn check_fragments(uid: &str, fragments: &[Vec<u8>], layout: Layout) -> Result<(), String> {
    match uid.trim_end_matches(['\0', ' ']) {
        uids::RLE_LOSSLESS => fragments.iter().enumerate().try_for_each(|(n, fragment)| {
            check_rle(fragment, layout).map_err(|m| format!("RLE fragment {}: {m}", n + 1))
        }),
        uids::JPEG_BASELINE8_BIT
        | uids::JPEG_EXTENDED12_BIT
        | uids::JPEG_LOSSLESS
        | uids::JPEG_LOSSLESS_SV1 => check_jpeg(&fragments.concat(), layout),
        _ => Ok(()),
    }
}

/// An RLE Lossless fragment (DICOM PS3.5 annex G): a 64-byte header of the segment count
/// and their offsets, then one PackBits segment per byte of a sample, each decoding to a
/// byte for every pixel.
fn check_rle(fragment: &[u8], layout: Layout) -> Result<(), String> {
    const HEADER: usize = 64;
    const MOST_SEGMENTS: usize = 15;
    if fragment.len() < HEADER {
        return Err(format!(
            "{} bytes, less than the {HEADER}-byte RLE header",
            fragment.len()
        ));
    }
    let word = |n: usize| {
        u32::from_le_bytes([
            fragment[4 * n],
            fragment[4 * n + 1],
            fragment[4 * n + 2],
            fragment[4 * n + 3],
        ]) as usize
    };
    let count = word(0);
    let needed = layout.samples * layout.bits / 8;
    if count < needed || count > MOST_SEGMENTS {
        return Err(format!(
            "its header declares {count} segments; {} sample(s) of {} bits need {needed}",
            layout.samples, layout.bits
        ));
    }
    let mut offsets: Vec<usize> = (1..=count).map(word).collect();
    offsets.push(fragment.len());
    let pixels = layout.rows * layout.columns;
    for segment in 0..needed {
        let (start, end) = (offsets[segment], offsets[segment + 1]);
        if start < HEADER || start > end {
            return Err(format!(
                "segment {} lies from byte {start} to {end} of {}",
                segment + 1,
                fragment.len()
            ));
        }
        let decoded = packbits_length(&fragment[start..end]);
        if decoded < pixels {
            return Err(format!(
                "segment {} decodes to {decoded} bytes, where the {}x{} frame has {pixels} pixels",
                segment + 1,
                layout.columns,
                layout.rows
            ));
        }
    }
    Ok(())
}

/// How many bytes PackBits `data` decodes to (a run cut short by the end counts none).
fn packbits_length(data: &[u8]) -> usize {
    let (mut at, mut length) = (0, 0);
    while at < data.len() {
        let header = data[at] as i8;
        at += 1;
        match header {
            -128 => {}
            h if h < 0 => {
                if at < data.len() {
                    length += (1 - isize::from(h)) as usize;
                }
                at += 1;
            }
            h => {
                let literal = h as usize + 1;
                length += literal.min(data.len() - at);
                at += literal;
            }
        }
    }
    length
}

/// JPEG streams (ISO 10918-1): every stream a decoder may start at (each SOI marker in the
/// data, as dicom-rs looks for the next frame's) must declare, in its first frame header, the
/// image's size and samples, decoding to no more bytes a sample than BitsAllocated holds.
fn check_jpeg(data: &[u8], layout: Layout) -> Result<(), String> {
    for start in 0..data.len().saturating_sub(1) {
        if data[start] != 0xFF || data[start + 1] != 0xD8 {
            continue;
        }
        let Some(frame) = first_frame_header(data, start + 2) else {
            continue;
        };
        // jpeg-decoder gives a byte a sample at 8 bits' precision, two at any other.
        let bytes = if frame.precision == 8 { 1 } else { 2 };
        if frame.columns != layout.columns
            || frame.rows != layout.rows
            || frame.components != layout.samples
            || 8 * bytes > layout.bits
        {
            return Err(format!(
                "the JPEG stream at byte {start} of the pixel data holds a {}x{} image of {} \
                 component(s) of {} bits, where the attributes declare {}x{}, {} sample(s) in \
                 {} bits",
                frame.columns,
                frame.rows,
                frame.components,
                frame.precision,
                layout.columns,
                layout.rows,
                layout.samples,
                layout.bits
            ));
        }
    }
    Ok(())
}

/// What a JPEG frame header (SOFn) declares.
struct FrameHeader {
    precision: usize,
    rows: usize,
    columns: usize,
    components: usize,
}

/// The first frame header after `at` (just past an SOI marker), found as a decoder finds
/// it: marker by marker, skipping each segment by its length and any bytes between them;
/// `None` where a scan, the end of the image or of the data comes first.
fn first_frame_header(data: &[u8], mut at: usize) -> Option<FrameHeader> {
    loop {
        while *data.get(at)? != 0xFF {
            at += 1;
        }
        while *data.get(at)? == 0xFF {
            at += 1;
        }
        let marker = *data.get(at)?;
        at += 1;
        match marker {
            0x00 | 0x01 | 0xD0..=0xD8 => {}
            0xD9 | 0xDA => return None,
            0xC0..=0xC3 | 0xC5..=0xC7 | 0xC9..=0xCB | 0xCD..=0xCF => {
                let byte = |n: usize| data.get(at + n).map(|&b| usize::from(b));
                return Some(FrameHeader {
                    precision: byte(2)?,
                    rows: byte(3)? << 8 | byte(4)?,
                    columns: byte(5)? << 8 | byte(6)?,
                    components: byte(7)?,
                });
            }
            _ => {
                let length = usize::from(*data.get(at)?) << 8 | usize::from(*data.get(at + 1)?);
                at += length.max(2);
            }
        }
    }
}
