//! DICOM series written from a volume with dicom-rs's writer, for the reader's tests: one
//! file a slice in shuffled order, or one enhanced multi-frame file, 16-bit with a rescale;
//! a slice's pixel data native, or compressed: RLE Lossless and JPEG Lossless (SV1) encoded
//! here (dicom-rs has no encoder for either), JPEG baseline by dicom-rs's transcoder (8-bit).

use std::path::{Path, PathBuf};

use angioscope::volume::Volume;
use dicom_core::value::{PixelFragmentSequence, Value};
use dicom_core::{DataElement, PrimitiveValue, VR, dicom_value};
use dicom_dictionary_std::{tags, uids};
use dicom_object::{FileMetaTableBuilder, InMemDicomObject};
use dicom_pixeldata::Transcode;
use dicom_transfer_syntax_registry::entries::JPEG_BASELINE;
use glam::DVec3;

/// How a slice's pixels are stored.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Encoding {
    /// As they are, in the transfer syntax of [`SeriesOptions::transfer_syntax`].
    Native,
    /// RLE Lossless, 16 bits.
    Rle,
    /// JPEG Lossless, first-order prediction, 16 bits.
    JpegLossless,
    /// JPEG baseline (lossy), 8 bits.
    JpegBaseline,
}

impl Encoding {
    fn bits(self) -> u16 {
        if self == Encoding::JpegBaseline {
            8
        } else {
            16
        }
    }

    fn transfer_syntax(self) -> Option<&'static str> {
        match self {
            Encoding::Native => None,
            Encoding::Rle => Some(uids::RLE_LOSSLESS),
            Encoding::JpegLossless => Some(uids::JPEG_LOSSLESS_SV1),
            Encoding::JpegBaseline => Some(uids::JPEG_BASELINE8_BIT),
        }
    }
}

/// How to write a series.
#[derive(Clone, Debug)]
pub struct SeriesOptions {
    pub uid: String,
    pub description: String,
    pub transfer_syntax: &'static str,
    /// Stored values are round((v - intercept) / slope), as u16.
    pub slope: f64,
    pub intercept: f64,
    /// Leave this slice out.
    pub skip: Option<usize>,
    /// Each slice's position moves this far along the row direction per slice (a tilt).
    pub shear: f64,
    pub encoding: Encoding,
}

impl SeriesOptions {
    /// Explicit little endian, slope and intercept that cover `volume`'s range in 16 bits.
    pub fn covering(volume: &Volume, uid: &str) -> SeriesOptions {
        let (lo, hi) = volume.finite_range();
        SeriesOptions {
            uid: uid.into(),
            description: format!("series {uid}"),
            transfer_syntax: uids::EXPLICIT_VR_LITTLE_ENDIAN,
            slope: f64::from(hi - lo).max(1e-6) / 65000.0,
            intercept: f64::from(lo),
            skip: None,
            shear: 0.0,
            encoding: Encoding::Native,
        }
    }

    /// [`SeriesOptions::covering`] in `encoding`, the slope covering the range in its bits.
    pub fn encoded(volume: &Volume, uid: &str, encoding: Encoding) -> SeriesOptions {
        let base = SeriesOptions::covering(volume, uid);
        let (lo, hi) = volume.finite_range();
        SeriesOptions {
            slope: if encoding.bits() == 8 {
                f64::from(hi - lo).max(1e-6) / 250.0
            } else {
                base.slope
            },
            encoding,
            ..base
        }
    }

    fn stored(&self, v: f32) -> u16 {
        let most = f64::from((1u32 << self.encoding.bits()) - 1);
        ((f64::from(v) - self.intercept) / self.slope)
            .round()
            .clamp(0.0, most) as u16
    }

    /// `volume` as the series stores it: every value quantised.
    pub fn quantised(&self, volume: &Volume) -> Volume {
        let data = volume
            .data
            .iter()
            .map(|&v| (self.intercept + self.slope * f64::from(self.stored(v))) as f32)
            .collect();
        Volume {
            data,
            ..volume.clone()
        }
    }
}

fn strs(values: &[f64]) -> PrimitiveValue {
    let text: Vec<String> = values.iter().map(|v| format!("{v:.6}")).collect();
    PrimitiveValue::Strs(text.into_iter().collect())
}

fn element(
    tag: dicom_core::Tag,
    vr: VR,
    value: impl Into<PrimitiveValue>,
) -> DataElement<InMemDicomObject> {
    DataElement::new(tag, vr, value.into())
}

/// The attributes every image of the series carries.
fn image_attributes(volume: &Volume, o: &SeriesOptions, instance: &str) -> InMemDicomObject {
    let [nx, ny, _] = volume.dims;
    let d = volume.direction;
    InMemDicomObject::from_element_iter([
        element(tags::SOP_CLASS_UID, VR::UI, uids::MR_IMAGE_STORAGE),
        element(tags::SOP_INSTANCE_UID, VR::UI, instance),
        element(tags::MODALITY, VR::CS, "MR"),
        element(tags::STUDY_INSTANCE_UID, VR::UI, "1.2.826.0.1.3680043.10.1"),
        element(tags::SERIES_INSTANCE_UID, VR::UI, o.uid.as_str()),
        element(tags::SERIES_DESCRIPTION, VR::LO, o.description.as_str()),
        element(
            tags::IMAGE_ORIENTATION_PATIENT,
            VR::DS,
            strs(&[
                d.x_axis.x, d.x_axis.y, d.x_axis.z, d.y_axis.x, d.y_axis.y, d.y_axis.z,
            ]),
        ),
        element(
            tags::PIXEL_SPACING,
            VR::DS,
            strs(&[volume.spacing.y, volume.spacing.x]),
        ),
        element(tags::SLICE_THICKNESS, VR::DS, strs(&[volume.spacing.z])),
        element(tags::SAMPLES_PER_PIXEL, VR::US, 1u16),
        element(tags::PHOTOMETRIC_INTERPRETATION, VR::CS, "MONOCHROME2"),
        element(tags::ROWS, VR::US, ny as u16),
        element(tags::COLUMNS, VR::US, nx as u16),
        element(tags::BITS_ALLOCATED, VR::US, o.encoding.bits()),
        element(tags::BITS_STORED, VR::US, o.encoding.bits()),
        element(tags::HIGH_BIT, VR::US, o.encoding.bits() - 1),
        element(tags::PIXEL_REPRESENTATION, VR::US, 0u16),
        element(
            tags::RESCALE_INTERCEPT,
            VR::DS,
            dicom_value!(Strs, [format!("{}", o.intercept)]),
        ),
        element(
            tags::RESCALE_SLOPE,
            VR::DS,
            dicom_value!(Strs, [format!("{}", o.slope)]),
        ),
    ])
}

/// Slice `k`'s ImagePositionPatient.
fn position(volume: &Volume, o: &SeriesOptions, k: usize) -> DVec3 {
    let d = volume.direction;
    volume.origin + d.z_axis * (k as f64 * volume.spacing.z) + d.x_axis * (k as f64 * o.shear)
}

/// Slice `k`'s stored values.
fn stored(volume: &Volume, o: &SeriesOptions, k: usize) -> Vec<u16> {
    let plane = volume.dims[0] * volume.dims[1];
    volume.data[k * plane..(k + 1) * plane]
        .iter()
        .map(|&v| o.stored(v))
        .collect()
}

/// Slice `k`'s stored pixels, little-endian bytes (one a pixel at 8 bits).
fn pixels(volume: &Volume, o: &SeriesOptions, k: usize) -> Vec<u8> {
    let values = stored(volume, o, k);
    if o.encoding.bits() == 8 {
        values.iter().map(|&v| v as u8).collect()
    } else {
        values.iter().flat_map(|v| v.to_le_bytes()).collect()
    }
}

/// Slice `k`'s pixel data element, in the series' encoding (JPEG baseline native: the
/// transcoder compresses it).
fn pixel_data(volume: &Volume, o: &SeriesOptions, k: usize) -> DataElement<InMemDicomObject> {
    let [columns, rows, _] = volume.dims;
    let fragment = match o.encoding {
        Encoding::Native | Encoding::JpegBaseline => {
            let vr = if o.encoding.bits() == 8 {
                VR::OB
            } else {
                VR::OW
            };
            return element(tags::PIXEL_DATA, vr, pixels(volume, o, k));
        }
        Encoding::Rle => rle(&stored(volume, o, k)),
        Encoding::JpegLossless => jpeg_lossless(&stored(volume, o, k), columns, rows),
    };
    DataElement::new(
        tags::PIXEL_DATA,
        VR::OB,
        Value::PixelSequence(PixelFragmentSequence::new(vec![], vec![fragment])),
    )
}

/// One RLE Lossless fragment of 16-bit `values` (DICOM PS3.5 annex G): the 64-byte header,
/// then the high bytes' PackBits segment and the low bytes', each padded to an even length.
pub fn rle(values: &[u16]) -> Vec<u8> {
    let high: Vec<u8> = values.iter().map(|v| (v >> 8) as u8).collect();
    let low: Vec<u8> = values.iter().map(|&v| v as u8).collect();
    let segments = [packbits(&high), packbits(&low)];
    let mut header = [0u32; 16];
    header[0] = 2;
    header[1] = 64;
    header[2] = 64 + segments[0].len() as u32;
    let mut out: Vec<u8> = header.iter().flat_map(|w| w.to_le_bytes()).collect();
    for segment in segments {
        out.extend(segment);
    }
    out
}

/// PackBits: runs of three or more equal bytes as (1 - n, byte), the rest as literals of at
/// most 128 (n - 1, bytes); a no-op byte (-128) pads it to an even length.
fn packbits(data: &[u8]) -> Vec<u8> {
    let mut out = Vec::new();
    let mut at = 0;
    let run_at = |i: usize| i + 2 < data.len() && data[i] == data[i + 1] && data[i] == data[i + 2];
    while at < data.len() {
        if run_at(at) {
            let run = data[at..]
                .iter()
                .take(128)
                .take_while(|&&b| b == data[at])
                .count();
            out.push((1 - run as i16) as i8 as u8);
            out.push(data[at]);
            at += run;
        } else {
            let start = at;
            while at < data.len() && at - start < 128 && !run_at(at) {
                at += 1;
            }
            out.push((at - start - 1) as u8);
            out.extend_from_slice(&data[start..at]);
        }
    }
    if out.len() % 2 == 1 {
        out.push(0x80);
    }
    out
}

/// A JPEG Lossless stream (ISO 10918-1 process 14, predictor 1: the sample to the left; the
/// first of a row the one above) of 16-bit `values`, one Huffman table of 5-bit codes, one
/// per difference category; padded to an even length.
pub fn jpeg_lossless(values: &[u16], columns: usize, rows: usize) -> Vec<u8> {
    let mut out = vec![0xFF, 0xD8];
    let mut segment = |marker: u8, body: &[u8]| {
        out.extend([0xFF, marker]);
        out.extend(((body.len() + 2) as u16).to_be_bytes());
        out.extend_from_slice(body);
    };
    let (c, r) = ((columns as u16).to_be_bytes(), (rows as u16).to_be_bytes());
    segment(0xC3, &[16, r[0], r[1], c[0], c[1], 1, 1, 0x11, 0]);
    let mut table = vec![0x00];
    table.extend((1..=16).map(|length| if length == 5 { 17 } else { 0 }));
    table.extend(0..=16);
    segment(0xC4, &table);
    segment(0xDA, &[1, 1, 0x00, 1, 0, 0]);
    let mut bits = BitWriter::default();
    for (n, &value) in values.iter().enumerate() {
        let (x, y) = (n % columns, n / columns);
        let predicted = match (x, y) {
            (0, 0) => 1 << 15,
            (0, _) => values[n - columns],
            _ => values[n - 1],
        };
        let difference = i32::from(value.wrapping_sub(predicted) as i16);
        let category = if difference == -32768 {
            16
        } else {
            32 - difference.unsigned_abs().leading_zeros()
        };
        bits.put(category, 5);
        if (1..16).contains(&category) {
            let extra = if difference < 0 {
                difference + (1 << category) - 1
            } else {
                difference
            };
            bits.put(extra as u32, category);
        }
    }
    out.extend(bits.finish());
    out.extend([0xFF, 0xD9]);
    if out.len() % 2 == 1 {
        out.push(0);
    }
    out
}

/// Entropy-coded bits, most significant first, with JPEG's byte stuffing.
#[derive(Default)]
struct BitWriter {
    bytes: Vec<u8>,
    pending: u32,
    count: u32,
}

impl BitWriter {
    fn put(&mut self, value: u32, length: u32) {
        for bit in (0..length).rev() {
            self.pending = self.pending << 1 | (value >> bit) & 1;
            self.count += 1;
            if self.count == 8 {
                self.byte();
            }
        }
    }

    fn byte(&mut self) {
        let byte = self.pending as u8;
        self.bytes.push(byte);
        if byte == 0xFF {
            self.bytes.push(0);
        }
        (self.pending, self.count) = (0, 0);
    }

    /// The bytes, the last padded with ones.
    fn finish(mut self) -> Vec<u8> {
        if self.count > 0 {
            let pad = 8 - self.count;
            self.put((1 << pad) - 1, pad);
        }
        self.bytes
    }
}

/// Writes `volume` into `dir` as one file a slice, named in a shuffled order; returns the
/// files.
pub fn write_series(volume: &Volume, dir: &Path, o: &SeriesOptions) -> Vec<PathBuf> {
    std::fs::create_dir_all(dir).unwrap();
    let nz = volume.dims[2];
    let mut order: Vec<usize> = (0..nz).collect();
    let mut state = 0x9E37_79B9_7F4A_7C15u64;
    for i in (1..nz).rev() {
        state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        order.swap(i, (state >> 33) as usize % (i + 1));
    }
    let mut files = Vec::new();
    for (name, &k) in order.iter().enumerate() {
        if o.skip == Some(k) {
            continue;
        }
        let instance = format!("{}.{}", o.uid, k + 1);
        let mut object = image_attributes(volume, o, &instance);
        object.put(element(
            tags::INSTANCE_NUMBER,
            VR::IS,
            dicom_value!(Strs, [format!("{}", k + 1)]),
        ));
        object.put(element(
            tags::IMAGE_POSITION_PATIENT,
            VR::DS,
            strs(&position(volume, o, k).to_array()),
        ));
        object.put(pixel_data(volume, o, k));
        let file = dir.join(format!("IM{name:05}"));
        let syntax = match o.encoding {
            Encoding::Rle | Encoding::JpegLossless => o.encoding.transfer_syntax(),
            Encoding::Native | Encoding::JpegBaseline => None,
        };
        let mut object = object
            .with_meta(
                FileMetaTableBuilder::new().transfer_syntax(syntax.unwrap_or(o.transfer_syntax)),
            )
            .unwrap();
        if o.encoding == Encoding::JpegBaseline {
            object.transcode(&JPEG_BASELINE.erased()).unwrap();
        }
        object.write_to_file(&file).unwrap();
        files.push(file);
    }
    files
}

/// Writes `volume` as one enhanced multi-frame file: each frame's position in its per-frame
/// functional group, orientation and spacing in the shared one.
pub fn write_multiframe(volume: &Volume, file: &Path, o: &SeriesOptions) {
    let nz = volume.dims[2];
    let mut object = image_attributes(volume, o, &format!("{}.1", o.uid));
    let orientation = object
        .take_element(tags::IMAGE_ORIENTATION_PATIENT)
        .unwrap();
    let spacing = object.take_element(tags::PIXEL_SPACING).unwrap();
    let sequence = |items: Vec<InMemDicomObject>, tag| {
        DataElement::new(tag, VR::SQ, dicom_core::value::DataSetSequence::from(items))
    };
    let shared = InMemDicomObject::from_element_iter([
        sequence(
            vec![InMemDicomObject::from_element_iter([orientation])],
            tags::PLANE_ORIENTATION_SEQUENCE,
        ),
        sequence(
            vec![InMemDicomObject::from_element_iter([spacing])],
            tags::PIXEL_MEASURES_SEQUENCE,
        ),
    ]);
    let frames: Vec<InMemDicomObject> = (0..nz)
        .map(|k| {
            let p = element(
                tags::IMAGE_POSITION_PATIENT,
                VR::DS,
                strs(&position(volume, o, k).to_array()),
            );
            InMemDicomObject::from_element_iter([sequence(
                vec![InMemDicomObject::from_element_iter([p])],
                tags::PLANE_POSITION_SEQUENCE,
            )])
        })
        .collect();
    object.put(sequence(
        vec![shared],
        tags::SHARED_FUNCTIONAL_GROUPS_SEQUENCE,
    ));
    object.put(sequence(frames, tags::PER_FRAME_FUNCTIONAL_GROUPS_SEQUENCE));
    object.put(element(
        tags::NUMBER_OF_FRAMES,
        VR::IS,
        dicom_value!(Strs, [format!("{nz}")]),
    ));
    let data: Vec<u8> = (0..nz).flat_map(|k| pixels(volume, o, k)).collect();
    object.put(element(tags::PIXEL_DATA, VR::OW, data));
    object
        .with_meta(FileMetaTableBuilder::new().transfer_syntax(o.transfer_syntax))
        .unwrap()
        .write_to_file(file)
        .unwrap();
}
