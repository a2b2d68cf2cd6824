//! The explorer's state, free of windows and GPUs: the scene and its field, the navigator, the
//! area plot along the path through the current branch, the cross-section at the camera, the
//! readouts and the render scale. The window feeds it a frame's intents and draws what it holds; tests drive
//! it directly.

use std::path::Path;

use crate::analysis::paths::{PathSpan, path_spans, path_through};
use crate::analysis::{
    BranchProfile, CrossSection, PlotPath, SectionPlane, nearest_wall, section_in_plane,
};
use crate::field::VesselField;
use crate::navigation::{Intents, Mode, Navigator, Place, Pose, Skeleton};
use crate::render::Camera;
use crate::scene::{Scene, load_scene};

/// The wall-distance readout looks this far, mm.
pub const WALL_REACH: f64 = 40.0;

/// The cross-section at the camera's place.
#[derive(Clone, Debug)]
pub struct SectionReadout {
    pub place: Place,
    /// In the plane through S(s) normal to T(s), whose e1 is the camera's right made
    /// orthogonal to T(s) (the panel draws it as the camera sees it).
    pub section: CrossSection,
}

/// Auto render scale: the inside view's resolution as a fraction of the window's, lowered
/// when the inside view takes longer than the target and raised when there is headroom. It
/// follows the inside view's own time, not the frame's: the panels and the compositor do not
/// shrink with the scale, and a frame that waits on them would only blur the view. The floor
/// is a quarter of the window each way (320x180 in a 1280x720 window), sharp enough to see
/// the wall; a still view is refined to full scale from there ([`crate::app::refine`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RenderScale {
    pub auto: bool,
    /// Fraction of the window's width and height, in [`RenderScale::MIN`, `max`].
    pub scale: f64,
    /// The largest scale, 1 unless the user lowers it.
    pub max: f64,
    /// The inside view's time target, ms.
    pub target_ms: f64,
    /// Smoothed inside view time, ms.
    smoothed_ms: Option<f64>,
}

impl Default for RenderScale {
    fn default() -> RenderScale {
        RenderScale {
            auto: true,
            scale: 1.0,
            max: 1.0,
            target_ms: 33.0,
            smoothed_ms: None,
        }
    }
}

impl RenderScale {
    pub const MIN: f64 = 0.25;

    /// Takes the last live inside view's time. Its cost goes with its pixels, the square
    /// of the scale, so a frame over the target scales by sqrt(target / time) at once (no
    /// lower than half); under 60% of the target the scale climbs by 10% a frame.
    pub fn update(&mut self, view_ms: f64) {
        if !(view_ms.is_finite() && view_ms > 0.0) {
            return;
        }
        let smoothed = self
            .smoothed_ms
            .map_or(view_ms, |s| 0.7 * s + 0.3 * view_ms);
        self.smoothed_ms = Some(smoothed);
        if self.auto {
            if view_ms > self.target_ms {
                self.scale *= (self.target_ms / view_ms).sqrt().max(0.5);
                self.smoothed_ms = None;
            } else if smoothed < 0.6 * self.target_ms {
                self.scale *= 1.1;
            }
        }
        self.scale = self.scale.clamp(Self::MIN, self.max.clamp(Self::MIN, 1.0));
    }

    /// The inside view's size for a window of `width` x `height` pixels, at least 1 x 1.
    pub fn size(&self, width: u32, height: u32) -> (u32, u32) {
        scaled(width, height, self.scale)
    }

    /// The size at the largest scale: what a still view is refined to
    /// ([`crate::app::refine`]).
    pub fn full_size(&self, width: u32, height: u32) -> (u32, u32) {
        scaled(width, height, self.max.clamp(Self::MIN, 1.0))
    }
}

fn scaled(width: u32, height: u32, scale: f64) -> (u32, u32) {
    let f = |n: u32| ((f64::from(n) * scale).round() as u32).max(1);
    (f(width), f(height))
}

/// Everything the explorer shows, and the camera.
pub struct Explorer {
    pub name: String,
    pub scene: Scene,
    pub field: VesselField,
    pub skeleton: Skeleton,
    pub navigator: Navigator,
    /// Per branch (`None` where its curve could not be made).
    pub profiles: Vec<Option<BranchProfile>>,
    /// The branch the plot's path runs through: the camera's, unless the user chose one.
    pub plot_branch: usize,
    pub follow_camera_branch: bool,
    /// The leaf the plot's path runs to (see [`Explorer::replot`]).
    pub plot_leaf: Option<usize>,
    /// Where the plot's path runs on each of its branches, root first.
    pub plot_spans: Vec<PathSpan>,
    /// F at the camera, and the distance to the nearest wall (mm).
    pub camera_value: f64,
    pub wall_distance: Option<f64>,
    pub section: Option<SectionReadout>,
    pub scale: RenderScale,
    /// Things the user should read: a moved start camera, a saved screenshot.
    pub messages: Vec<String>,
    /// Simulated or wall-clock seconds since the scene opened.
    pub clock: f64,
}

impl Explorer {
    /// Opens `scene` (already checked, with its field): the navigator at the scene's start
    /// camera (moved onto the skeleton if it is outside the lumen), the area curves of all
    /// branches with their lesions. Fails where no point of the skeleton is in the lumen.
    pub fn new(name: &str, scene: Scene, field: VesselField) -> Result<Explorer, String> {
        let skeleton = Skeleton::new(&scene);
        let start = Camera::start(&scene)
            .and_then(|c| Pose::from_camera(&c))
            .ok_or_else(|| format!("{name}: the scene has no start camera and no sections"))?;
        let (navigator, message) = Navigator::new(&field, &skeleton, start);
        let navigator =
            navigator.ok_or_else(|| format!("{name}: {}", message.clone().unwrap_or_default()))?;
        let profiles = (0..scene.branches.len())
            .map(|b| BranchProfile::new(&field, &scene, b))
            .collect();
        let mut explorer = Explorer {
            name: name.into(),
            scene,
            field,
            skeleton,
            navigator,
            profiles,
            plot_branch: 0,
            follow_camera_branch: true,
            plot_leaf: None,
            plot_spans: Vec::new(),
            camera_value: 0.0,
            wall_distance: None,
            section: None,
            scale: RenderScale::default(),
            messages: message.into_iter().collect(),
            clock: 0.0,
        };
        explorer.refresh();
        Ok(explorer)
    }

    /// Reads, checks and opens the scene file `path`; its warnings become messages. The
    /// error says what is wrong and where (file:line:col, branch and section).
    pub fn load(path: &Path) -> Result<Explorer, String> {
        let name = path.display().to_string();
        let loaded = load_scene(path).map_err(|e| e.to_string())?;
        let field = VesselField::new(&loaded.scene).map_err(|e| format!("{name}: {e}"))?;
        let mut explorer = Explorer::new(&name, loaded.scene, field)?;
        explorer.messages.splice(
            0..0,
            loaded.warnings.into_iter().map(|w| format!("warning: {w}")),
        );
        Ok(explorer)
    }

    /// One frame: `dt` seconds with `intents`, then the readouts.
    pub fn update(&mut self, intents: &Intents, dt: f64) {
        self.navigator
            .step(&self.field, &self.skeleton, intents, dt);
        self.clock += dt;
        self.refresh();
    }

    /// Recomputes the readouts from the camera: F, the wall distance, the cross-section,
    /// the plot's branch.
    pub fn refresh(&mut self) {
        let pose = self.navigator.pose;
        self.camera_value = self.field.value(pose.position);
        self.wall_distance = nearest_wall(&self.field, pose.position, WALL_REACH);
        let place = self.place();
        if let Some(place) = place
            && self.follow_camera_branch
        {
            self.plot_branch = place.branch;
        }
        self.replot();
        self.section = place.and_then(|place| {
            let origin = self.skeleton.point(place)?;
            let normal = self.skeleton.tangent(place)?;
            let plane = SectionPlane::new(origin, normal, pose.right())?;
            Some(SectionReadout {
                place,
                section: section_in_plane(&self.field, plane),
            })
        });
    }

    /// The camera's place on the skeleton.
    pub fn place(&self) -> Option<Place> {
        self.navigator.place(&self.skeleton)
    }

    /// The path the plot shows: the root-to-leaf path through [`Explorer::plot_branch`]
    /// ([`path_through`]) toward [`Explorer::plot_leaf`] (the leaf the user picked, else the
    /// one the path ran to before, so that flying back up a path keeps it; a leaf not below
    /// the branch gives way to the child of the largest mean area at each division). Its
    /// spans are recomputed only when its branches change; the leaf it runs to becomes
    /// `plot_leaf`.
    pub fn replot(&mut self) {
        if self.plot_branch >= self.scene.branches.len() {
            self.plot_spans.clear();
            return;
        }
        let profiles = &self.profiles;
        let size = |b: usize| profiles[b].as_ref().map_or(0.0, BranchProfile::mean_area);
        let path = path_through(&self.scene, self.plot_branch, self.plot_leaf, size);
        self.plot_leaf = path.last().copied();
        if self
            .plot_spans
            .iter()
            .map(|s| s.branch)
            .eq(path.iter().copied())
        {
            return;
        }
        let length = |b: usize| profiles[b].as_ref().map_or(0.0, |p| p.curve.length);
        self.plot_spans = path_spans(&self.scene, &path, length).unwrap_or_default();
    }

    /// Shows the path through `branch` in the plot, no longer following the camera.
    pub fn show_branch(&mut self, branch: usize) {
        self.plot_branch = branch;
        self.follow_camera_branch = false;
        self.replot();
    }

    /// Shows the path to `leaf` in the plot (through the plotted branch, if `leaf` lies below
    /// it).
    pub fn show_leaf(&mut self, leaf: usize) {
        self.plot_leaf = Some(leaf);
        self.replot();
    }

    /// The plot: the area curves along the plotted path (`None` where a branch of it has no
    /// area curve).
    pub fn plot(&self) -> Option<PlotPath<'_>> {
        if self.plot_spans.is_empty() {
            return None;
        }
        PlotPath::along(&self.plot_spans, |b| {
            let p = self.profiles.get(b)?.as_ref()?;
            Some((&p.curve, &p.lesions[..], p.trend))
        })
    }

    /// The plot's marker: the camera's s on the plotted path, where the path runs over the
    /// camera's place.
    pub fn marker(&self) -> Option<f64> {
        let place = self.place()?;
        self.plot_spans
            .iter()
            .find(|span| span.branch == place.branch && (span.from..=span.to).contains(&place.s))
            .map(|span| span.path_s(place.s))
    }

    /// A click on the plot at the path's `s`: the autopilot flies to that point of the
    /// plotted path (guided mode stays guided).
    pub fn seek_plot(&mut self, s: f64) {
        let Some(span) = self
            .plot_spans
            .iter()
            .find(|span| (span.offset..=span.end()).contains(&s))
        else {
            return;
        };
        let place = Place {
            branch: span.branch,
            s: span.branch_s(s),
        };
        self.navigator.seek(&self.field, &self.skeleton, place);
    }

    /// Flies to the start of `branch` (the branch list).
    pub fn fly_to_branch(&mut self, branch: usize) {
        if self.skeleton.branch(branch).is_some() {
            self.navigator
                .seek(&self.field, &self.skeleton, Place { branch, s: 0.0 });
        }
    }

    pub fn set_mode(&mut self, mode: Mode) {
        self.navigator.set_mode(mode, &self.field, &self.skeleton);
    }
}
