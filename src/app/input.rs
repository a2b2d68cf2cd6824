//! Input, device-independent: the keys, buttons and axes the explorer knows, the events a
//! window or a script delivers, and the held state that turns them into one frame's
//! [`Intents`] and [`Command`]s. The window maps winit and gilrs events onto these; scripts
//! name them (`key_down W`, `gamepad_axis left_x 0.5`).

use std::collections::{HashMap, HashSet};

use glam::{DVec2, DVec3};

use crate::navigation::{Intents, Mode};

/// Keyboard keys with a meaning in the explorer (see [`CONTROLS`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Key {
    W,
    A,
    S,
    D,
    Q,
    E,
    R,
    F,
    G,
    P,
    X,
    C,
    T,
    O,
    K,
    M,
    Space,
    Shift,
    Left,
    Right,
    Up,
    Down,
    BracketLeft,
    BracketRight,
    F8,
    F9,
    F12,
    Question,
    Escape,
}

impl Key {
    /// The key of a script name: a letter, `space`, `shift`, `left`..., `[`, `]`, `f12`, `?`,
    /// `escape` (case-insensitive).
    pub fn from_name(name: &str) -> Option<Key> {
        use Key::*;
        Some(match name.to_ascii_lowercase().as_str() {
            "w" => W,
            "a" => A,
            "s" => S,
            "d" => D,
            "q" => Q,
            "e" => E,
            "r" => R,
            "f" => F,
            "g" => G,
            "p" => P,
            "x" => X,
            "c" => C,
            "t" => T,
            "o" => O,
            "k" => K,
            "m" => M,
            "space" => Space,
            "shift" => Shift,
            "left" => Left,
            "right" => Right,
            "up" => Up,
            "down" => Down,
            "[" => BracketLeft,
            "]" => BracketRight,
            "f8" => F8,
            "f9" => F9,
            "f12" => F12,
            "?" => Question,
            "escape" | "esc" => Escape,
            _ => return None,
        })
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum MouseButton {
    Left,
    Right,
    Middle,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum GamepadAxis {
    LeftX,
    LeftY,
    RightX,
    RightY,
    LeftTrigger,
    RightTrigger,
}

impl GamepadAxis {
    pub fn from_name(name: &str) -> Option<GamepadAxis> {
        use GamepadAxis::*;
        Some(match name.to_ascii_lowercase().as_str() {
            "left_x" => LeftX,
            "left_y" => LeftY,
            "right_x" => RightX,
            "right_y" => RightY,
            "left_trigger" => LeftTrigger,
            "right_trigger" => RightTrigger,
            _ => return None,
        })
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum GamepadButton {
    A,
    B,
    X,
    Y,
    LeftBumper,
    RightBumper,
    DPadLeft,
    DPadRight,
    DPadUp,
    DPadDown,
    Start,
}

impl GamepadButton {
    pub fn from_name(name: &str) -> Option<GamepadButton> {
        use GamepadButton::*;
        Some(match name.to_ascii_lowercase().as_str() {
            "a" => A,
            "b" => B,
            "x" => X,
            "y" => Y,
            "left_bumper" | "lb" => LeftBumper,
            "right_bumper" | "rb" => RightBumper,
            "dpad_left" => DPadLeft,
            "dpad_right" => DPadRight,
            "dpad_up" => DPadUp,
            "dpad_down" => DPadDown,
            "start" => Start,
            _ => return None,
        })
    }
}

/// One input event, from the window, a gamepad or a script.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum InputEvent {
    KeyDown(Key),
    KeyUp(Key),
    /// Mouse motion, pixels (x right, y down).
    MouseMove(DVec2),
    ButtonDown(MouseButton),
    ButtonUp(MouseButton),
    /// Scroll, lines (positive away from the user).
    Scroll(f64),
    /// A stick (-1..1, y up) or trigger (0..1) position.
    GamepadAxis(GamepadAxis, f64),
    GamepadButtonDown(GamepadButton),
    GamepadButtonUp(GamepadButton),
}

/// What the window does, beyond moving the camera.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Command {
    Screenshot,
    ToggleHelp,
    ToggleOverview,
    ToggleAreaColour,
    ToggleCapture,
    SetMode(Mode),
    Tour,
    ToggleRecording,
    RecordRoute,
    /// Escape: release the mouse, close the help.
    Release,
}

/// The controls, as the help overlay and the README list them.
pub const CONTROLS: &[(&str, &str)] = &[
    ("W A S D", "forward, left, back, right"),
    ("Q / E", "down / up"),
    ("R / F", "roll left / right"),
    ("arrow keys", "turn"),
    ("right-drag, or M to capture", "look around"),
    ("Shift", "fast (x4)"),
    ("scroll wheel", "speed"),
    ("Space", "autopilot on / off"),
    ("G", "guided: the autopilot flies, you look"),
    ("T", "tour every branch"),
    ("P", "pause the autopilot"),
    ("X", "reverse the autopilot"),
    ("[ / ]", "branch to take at the next bifurcation"),
    ("C", "recentre on the skeleton"),
    ("O", "overview on / off"),
    ("K", "colour the wall by lumen area on / off"),
    ("F9", "record the flight: start / stop"),
    ("F8", "record the autopilot's route from its start"),
    ("F12", "screenshot"),
    ("?", "this help"),
    (
        "gamepad",
        "left stick move, right stick look, triggers down/up, bumpers roll",
    ),
    ("", "A autopilot, B reverse, D-pad branch, Start recentre"),
];

/// Mouse look, radians per pixel.
pub const MOUSE_LOOK: f64 = 0.003;
/// Radial dead zone of the sticks; deflection beyond it is rescaled to 0..1.
pub const STICK_DEAD_ZONE: f64 = 0.15;
/// Dead zone of the triggers.
pub const TRIGGER_DEAD_ZONE: f64 = 0.05;

/// Held keys, buttons and axes, and what happened since the last frame.
#[derive(Clone, Debug, Default)]
pub struct InputState {
    keys: HashSet<Key>,
    buttons: HashSet<MouseButton>,
    pad_buttons: HashSet<GamepadButton>,
    axes: HashMap<GamepadAxis, f64>,
    /// The mouse looks without a button held.
    pub captured: bool,
    mouse: DVec2,
    scroll: f64,
    pressed: Vec<Press>,
}

#[derive(Clone, Copy, Debug, PartialEq)]
enum Press {
    Key(Key),
    Pad(GamepadButton),
}

impl InputState {
    pub fn apply(&mut self, event: InputEvent) {
        match event {
            InputEvent::KeyDown(k) => {
                if self.keys.insert(k) {
                    self.pressed.push(Press::Key(k));
                }
            }
            InputEvent::KeyUp(k) => {
                self.keys.remove(&k);
            }
            InputEvent::MouseMove(d) => {
                if d.is_finite() && (self.captured || self.buttons.contains(&MouseButton::Right)) {
                    self.mouse += d;
                }
            }
            InputEvent::ButtonDown(b) => {
                self.buttons.insert(b);
            }
            InputEvent::ButtonUp(b) => {
                self.buttons.remove(&b);
            }
            InputEvent::Scroll(y) => {
                if y.is_finite() {
                    self.scroll += y;
                }
            }
            InputEvent::GamepadAxis(a, v) => {
                self.axes.insert(
                    a,
                    if v.is_finite() {
                        v.clamp(-1.0, 1.0)
                    } else {
                        0.0
                    },
                );
            }
            InputEvent::GamepadButtonDown(b) => {
                if self.pad_buttons.insert(b) {
                    self.pressed.push(Press::Pad(b));
                }
            }
            InputEvent::GamepadButtonUp(b) => {
                self.pad_buttons.remove(&b);
            }
        }
    }

    /// Forgets every held key and button (the window lost focus).
    pub fn release_all(&mut self) {
        self.keys.clear();
        self.buttons.clear();
        self.pad_buttons.clear();
        self.axes.clear();
    }

    /// This frame's intents and commands; clears what happened since the last frame.
    pub fn frame(&mut self) -> (Intents, Vec<Command>) {
        let key = |k| f64::from(u8::from(self.keys.contains(&k)));
        let pad = |b| f64::from(u8::from(self.pad_buttons.contains(&b)));
        let axis = |a| self.axes.get(&a).copied().unwrap_or(0.0);
        let left = stick(axis(GamepadAxis::LeftX), axis(GamepadAxis::LeftY));
        let right = stick(axis(GamepadAxis::RightX), axis(GamepadAxis::RightY));
        let trigger = |a| dead_zone(axis(a).max(0.0), TRIGGER_DEAD_ZONE);
        let mut intents = Intents {
            motion: DVec3::new(
                key(Key::D) - key(Key::A) + left.x,
                key(Key::E) - key(Key::Q) + trigger(GamepadAxis::RightTrigger)
                    - trigger(GamepadAxis::LeftTrigger),
                key(Key::W) - key(Key::S) + left.y,
            ),
            turn: DVec3::new(
                key(Key::Right) - key(Key::Left) + right.x,
                key(Key::Up) - key(Key::Down) + right.y,
                key(Key::F) - key(Key::R) + pad(GamepadButton::RightBumper)
                    - pad(GamepadButton::LeftBumper),
            ),
            look: DVec2::new(self.mouse.x, -self.mouse.y) * MOUSE_LOOK,
            fast: self.keys.contains(&Key::Shift),
            speed_steps: self.scroll,
            ..Intents::default()
        };
        let mut commands = Vec::new();
        for press in self.pressed.drain(..) {
            match press {
                Press::Key(Key::Space) | Press::Pad(GamepadButton::A) => {
                    intents.toggle_autopilot = true
                }
                Press::Key(Key::X) | Press::Pad(GamepadButton::B) => intents.reverse = true,
                Press::Key(Key::P) => intents.pause = true,
                Press::Key(Key::BracketLeft) | Press::Pad(GamepadButton::DPadLeft) => {
                    intents.pick -= 1
                }
                Press::Key(Key::BracketRight) | Press::Pad(GamepadButton::DPadRight) => {
                    intents.pick += 1
                }
                Press::Pad(GamepadButton::DPadUp) => intents.speed_steps += 1.0,
                Press::Pad(GamepadButton::DPadDown) => intents.speed_steps -= 1.0,
                Press::Key(Key::C) | Press::Pad(GamepadButton::Start) => intents.recentre = true,
                Press::Key(Key::G) => commands.push(Command::SetMode(Mode::Guided)),
                Press::Key(Key::T) => commands.push(Command::Tour),
                Press::Key(Key::O) => commands.push(Command::ToggleOverview),
                Press::Key(Key::K) => commands.push(Command::ToggleAreaColour),
                Press::Key(Key::M) => commands.push(Command::ToggleCapture),
                Press::Key(Key::F12) => commands.push(Command::Screenshot),
                Press::Key(Key::F9) => commands.push(Command::ToggleRecording),
                Press::Key(Key::F8) => commands.push(Command::RecordRoute),
                Press::Key(Key::Question) => commands.push(Command::ToggleHelp),
                Press::Key(Key::Escape) => commands.push(Command::Release),
                _ => {}
            }
        }
        self.mouse = DVec2::ZERO;
        self.scroll = 0.0;
        (intents, commands)
    }
}

/// A stick's position with the radial dead zone removed and the rest rescaled to 0..1.
fn stick(x: f64, y: f64) -> DVec2 {
    let v = DVec2::new(x, y);
    let r = v.length();
    // NaN compares false: a stick reporting NaN is at rest.
    if r.partial_cmp(&STICK_DEAD_ZONE) != Some(std::cmp::Ordering::Greater) {
        return DVec2::ZERO;
    }
    v / r * dead_zone(r.min(1.0), STICK_DEAD_ZONE)
}

fn dead_zone(v: f64, zone: f64) -> f64 {
    if v > zone {
        (v - zone) / (1.0 - zone)
    } else {
        0.0
    }
}
