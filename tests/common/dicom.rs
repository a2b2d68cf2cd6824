//! DICOM series written from a volume with dicom-rs's writer, for the reader's tests: one
//! file a slice in shuffled order, or one enhanced multi-frame file, 16-bit with a rescale.

use std::path::{Path, PathBuf};

use angioscope::reconstruct::Volume;
use dicom_core::{DataElement, PrimitiveValue, VR, dicom_value};
use dicom_dictionary_std::{tags, uids};
use dicom_object::{FileMetaTableBuilder, InMemDicomObject};
use glam::DVec3;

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
        }
    }

    fn stored(&self, v: f32) -> u16 {
        ((f64::from(v) - self.intercept) / self.slope)
            .round()
            .clamp(0.0, 65535.0) as u16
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
        element(tags::BITS_ALLOCATED, VR::US, 16u16),
        element(tags::BITS_STORED, VR::US, 16u16),
        element(tags::HIGH_BIT, VR::US, 15u16),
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

/// Slice `k`'s stored pixels, little-endian bytes.
fn pixels(volume: &Volume, o: &SeriesOptions, k: usize) -> Vec<u8> {
    let plane = volume.dims[0] * volume.dims[1];
    volume.data[k * plane..(k + 1) * plane]
        .iter()
        .flat_map(|&v| o.stored(v).to_le_bytes())
        .collect()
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
        object.put(element(tags::PIXEL_DATA, VR::OW, pixels(volume, o, k)));
        let file = dir.join(format!("IM{name:05}"));
        object
            .with_meta(FileMetaTableBuilder::new().transfer_syntax(o.transfer_syntax))
            .unwrap()
            .write_to_file(&file)
            .unwrap();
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
