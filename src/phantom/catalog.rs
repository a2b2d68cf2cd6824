//! The phantom designs: vessels whose true lumen, and so whose true area A(s), is known
//! exactly.

use std::f64::consts::{FRAC_PI_2, PI};

use glam::{DQuat, DVec3};

use super::{BranchDesign, Design, Lumen};

/// Names `angioscope generate` accepts, in the order the README lists them.
pub const PHANTOMS: [&str; 8] = [
    "tube", "bend", "stenosis", "aneurysm", "ellipse", "crescent", "carotid", "tree",
];

/// The design called `name`, or `None` for an unknown name.
pub fn design(name: &str) -> Option<Design> {
    let d = match name {
        "tube" => single(
            name,
            "A straight tube, circular, r = 3 mm, 40 mm long.",
            line(40.0),
            |_| Lumen::circle(3.0),
        ),
        "bend" => single(
            name,
            "A tube of r = 3 mm along 10 mm straight, a 90 degree arc of radius 15 mm and 10 mm \
             straight; A = 9 pi everywhere (the cross-section normal to the centreline is a disc).",
            bend_path(),
            |_| Lumen::circle(3.0),
        ),
        "stenosis" => single(
            name,
            "A straight tube, r = 3 mm, 60 mm long, with an eccentric lesion centred at \
             s = 30 mm, 10 mm long: A(s) = 9 pi (1 - 0.7 b(s)), b a raised cosine of width 10 mm, \
             so 70% area stenosis at s = 30; the lumen's centre moves 0.8 (3 - r) towards N.",
            line(60.0),
            |s| {
                let r = (9.0 * (1.0 - 0.7 * bump(s, 30.0, 10.0))).sqrt();
                Lumen::Circle {
                    radius: r,
                    offset: 0.8 * (3.0 - r),
                }
            },
        ),
        "aneurysm" => single(
            name,
            "A straight tube, r = 3 mm, 80 mm long, with a fusiform aneurysm centred at s = 40 mm, \
             30 mm long: r(s) = 3 (1 + b(s)), twice the diameter at its centre.",
            line(80.0),
            |s| Lumen::circle(3.0 * (1.0 + bump(s, 40.0, 30.0))),
        ),
        "ellipse" => single(
            name,
            "A straight tube of elliptical lumen, semi-axes 4 mm (along N) and 2 mm, 40 mm long; \
             A = 8 pi.",
            line(40.0),
            |_| Lumen::Ellipse { a: 4.0, b: 2.0 },
        ),
        "crescent" => single(
            name,
            "A straight tube of crescent lumen, 40 mm long: the band within 1 mm of an arc of \
             radius 2.5 mm spanning 220 degrees (a lumen pressed in by plaque); \
             A = 2 w L + pi w^2 with w = 1, L = 2.5 (220 degrees in radians).",
            line(40.0),
            |_| CRESCENT,
        ),
        "carotid" => carotid(),
        "tree" => tree(),
        _ => return None,
    };
    Some(d)
}

const CRESCENT: Lumen = Lumen::Crescent {
    bend: 2.5,
    half_angle: 110.0 * PI / 180.0,
    half_width: 1.0,
};

/// A raised cosine of `width` centred at `centre`: 1 there, 0 from width / 2 away, C^1.
pub fn bump(s: f64, centre: f64, width: f64) -> f64 {
    let x = (s - centre) / width;
    if x.abs() >= 0.5 {
        0.0
    } else {
        0.5 * (1.0 + (2.0 * PI * x).cos())
    }
}

/// 0 below `a`, 1 above `b`, the C^1 cubic smoothstep between.
fn smoothstep(a: f64, b: f64, x: f64) -> f64 {
    let t = ((x - a) / (b - a)).clamp(0.0, 1.0);
    t * t * (3.0 - 2.0 * t)
}

fn single(
    name: &str,
    description: &str,
    path: Vec<DVec3>,
    lumen: impl Fn(f64) -> Lumen + Send + Sync + 'static,
) -> Design {
    Design {
        name: name.into(),
        description: description.into(),
        branches: vec![BranchDesign {
            name: name.into(),
            parent: None,
            path,
            lumen: Box::new(lumen),
        }],
    }
}

/// Points every `step` or closer from `a` to `b`, both included.
fn segment(a: DVec3, b: DVec3, step: f64) -> Vec<DVec3> {
    let n = ((a.distance(b) / step).ceil() as usize).max(1);
    (0..=n).map(|i| a.lerp(b, i as f64 / n as f64)).collect()
}

/// A straight centreline of `length` along +z from the origin.
fn line(length: f64) -> Vec<DVec3> {
    segment(DVec3::ZERO, DVec3::Z * length, 1.0)
}

fn bend_path() -> Vec<DVec3> {
    let mut path = segment(DVec3::ZERO, DVec3::new(0.0, 0.0, 10.0), 0.5);
    let r = 15.0;
    let n = 48;
    path.extend((1..=n).map(|i| {
        let a = FRAC_PI_2 * i as f64 / n as f64;
        DVec3::new(r - r * a.cos(), 0.0, 10.0 + r * a.sin())
    }));
    path.extend(
        segment(
            DVec3::new(r, 0.0, 10.0 + r),
            DVec3::new(r + 10.0, 0.0, 10.0 + r),
            0.5,
        )
        .into_iter()
        .skip(1),
    );
    path
}

/// A quadratic Bezier from `start` leaving along `heading` towards `end`, sampled about
/// every 0.5 mm: a gently curved vessel.
fn curve(start: DVec3, heading: DVec3, end: DVec3) -> Vec<DVec3> {
    let control = start + heading.normalize() * 0.4 * start.distance(end);
    let n = ((start.distance(end) / 0.5).ceil() as usize).max(2);
    (0..=n)
        .map(|i| {
            let t = i as f64 / n as f64;
            start * (1.0 - t) * (1.0 - t) + control * 2.0 * t * (1.0 - t) + end * t * t
        })
        .collect()
}

fn carotid() -> Design {
    let bifurcation = DVec3::new(0.0, 0.0, 45.0);
    let ica_dir = DQuat::from_rotation_x(-18f64.to_radians()) * DVec3::Z;
    let eca_dir = DQuat::from_rotation_x(28f64.to_radians()) * DVec3::Z;
    let branch =
        |name: &str, parent, path, lumen: Box<dyn Fn(f64) -> Lumen + Send + Sync>| BranchDesign {
            name: name.into(),
            parent,
            path,
            lumen,
        };
    Design {
        name: "carotid".into(),
        description: "A carotid bifurcation: CCA r = 3.2 mm, 45 mm; ICA 50 mm with a carotid bulb \
                      (r up to about 3.6 mm over its first 14 mm) and a stenosis centred at \
                      s = 18 mm, 10 mm long, r(s) = r_healthy(s) (1 - 0.65 b(s)): 65% diameter \
                      stenosis against the distal ICA (NASCET), 87.75% area; ECA r = 2.2 -> 1.8 \
                      mm, 35 mm."
            .into(),
        branches: vec![
            branch(
                "CCA",
                None,
                curve(DVec3::ZERO, DVec3::new(0.05, 0.0, 1.0), bifurcation),
                Box::new(|_| Lumen::circle(3.2)),
            ),
            branch(
                "ICA",
                Some(0),
                curve(
                    bifurcation,
                    DVec3::Z + ica_dir,
                    bifurcation + ica_dir * 50.0,
                ),
                Box::new(|s| {
                    let healthy = 3.2 - 0.7 * smoothstep(0.0, 14.0, s)
                        + 0.6 * (PI * s.min(14.0) / 14.0).sin().powi(2);
                    Lumen::circle(healthy * (1.0 - 0.65 * bump(s, 18.0, 10.0)))
                }),
            ),
            branch(
                "ECA",
                Some(0),
                curve(
                    bifurcation,
                    DVec3::Z + eca_dir,
                    bifurcation + eca_dir * 35.0,
                ),
                Box::new(|s| Lumen::circle(2.2 - 0.4 * (s / 35.0).min(1.0))),
            ),
        ],
    }
}

fn tree() -> Design {
    let mut branches = Vec::new();
    let taper = |r0: f64, r1: f64, length: f64| {
        move |s: f64| Lumen::circle(r0 + (r1 - r0) * (s / length).clamp(0.0, 1.0))
    };
    let root_end = DVec3::new(0.0, 0.0, 50.0);
    branches.push(BranchDesign {
        name: "root".into(),
        parent: None,
        path: curve(DVec3::ZERO, DVec3::new(0.1, 0.0, 1.0), root_end),
        lumen: Box::new(taper(5.0, 4.2, 50.0)),
    });
    for (i, side) in [-1.0, 1.0].into_iter().enumerate() {
        let dir = DQuat::from_rotation_y(side * 35f64.to_radians()) * DVec3::Z;
        let end = root_end + dir * 40.0;
        let parent = branches.len();
        branches.push(BranchDesign {
            name: format!("L{}", i + 1),
            parent: Some(0),
            path: curve(root_end, DVec3::Z + dir, end),
            lumen: Box::new(taper(3.6, 2.6, 40.0)),
        });
        for (j, twist) in [-1.0, 1.0].into_iter().enumerate() {
            let child = DQuat::from_rotation_x(twist * 35f64.to_radians()) * dir;
            branches.push(BranchDesign {
                name: format!("L{}.{}", i + 1, j + 1),
                parent: Some(parent),
                path: curve(end, dir + child, end + child * 28.0),
                lumen: Box::new(taper(2.2, 1.0, 28.0)),
            });
        }
    }
    Design {
        name: "tree".into(),
        description: "A binary tree of 7 branches over 3 levels: root r 5 -> 4.2 mm over 50 mm, \
                      two branches r 3.6 -> 2.6 mm over 40 mm at 35 degrees, four r 2.2 -> 1.0 mm \
                      over 28 mm; radii taper linearly along each branch."
            .into(),
        branches,
    }
}
