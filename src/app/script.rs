//! Scripted input for `angioscope view --script FILE`: text, one event a line,
//! `SECONDS EVENT ARGS`, `#` starts a comment. Events:
//!
//! ```text
//! key_down W            key_up W             (keys as input::Key::from_name)
//! mouse_move DX DY      scroll DY
//! button_down right     button_up right      (left, right, middle)
//! gamepad_axis left_x 0.5                    (left_x/y, right_x/y, left_trigger, right_trigger)
//! gamepad_button a                           (a press and release; also _down / _up)
//! ```
//!
//! SECONDS is the time of the event on the explorer's clock, which under a script is
//! simulated (see `app::window`), so a script replays the same on any machine.

use std::path::Path;

use glam::DVec2;

use super::input::{GamepadAxis, GamepadButton, InputEvent, Key, MouseButton};

/// A parse error: where (file:line:col) and what.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{file}:{line}:{column}: {message}")]
pub struct ScriptError {
    pub file: String,
    pub line: usize,
    pub column: usize,
    pub message: String,
}

/// A script: events in time order (stable for equal times).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Script {
    pub events: Vec<(f64, InputEvent)>,
}

impl Script {
    pub fn load(path: &Path) -> Result<Script, ScriptError> {
        let text = crate::io::files::read_text(path, 8).map_err(|e| ScriptError {
            file: path.display().to_string(),
            line: 0,
            column: 0,
            message: format!("cannot read the script: {e}"),
        })?;
        Script::parse(&text, &path.display().to_string())
    }

    /// Parses `text`; `file` names it in errors.
    pub fn parse(text: &str, file: &str) -> Result<Script, ScriptError> {
        let mut events = Vec::new();
        for (i, line) in text.lines().enumerate() {
            let content = line.split('#').next().unwrap_or("");
            let words: Vec<(usize, &str)> = words(content);
            if words.is_empty() {
                continue;
            }
            let fail = |k: usize, message: String| ScriptError {
                file: file.into(),
                line: i + 1,
                column: words.get(k).map_or(line.len() + 1, |w| w.0 + 1),
                message,
            };
            let number = |k: usize, what: &str| -> Result<f64, ScriptError> {
                let (_, w) = words
                    .get(k)
                    .ok_or_else(|| fail(k, format!("expected {what}")))?;
                w.parse::<f64>()
                    .ok()
                    .filter(|v| v.is_finite())
                    .ok_or_else(|| fail(k, format!("expected {what}, found `{w}`")))
            };
            let name = |k: usize, what: &str| -> Result<&str, ScriptError> {
                words
                    .get(k)
                    .map(|w| w.1)
                    .ok_or_else(|| fail(k, format!("expected {what}")))
            };
            let time = number(0, "a time in seconds")?;
            if time < 0.0 {
                return Err(fail(0, format!("the time {time} is negative")));
            }
            let event = name(1, "an event")?;
            let key = |k| {
                let n = name(k, "a key")?;
                Key::from_name(n).ok_or_else(|| fail(k, format!("unknown key `{n}`")))
            };
            let button = |k| {
                let n = name(k, "a mouse button (left, right, middle)")?;
                match n.to_ascii_lowercase().as_str() {
                    "left" => Ok(MouseButton::Left),
                    "right" => Ok(MouseButton::Right),
                    "middle" => Ok(MouseButton::Middle),
                    _ => Err(fail(
                        k,
                        format!("unknown mouse button `{n}` (left, right, middle)"),
                    )),
                }
            };
            let pad = |k| {
                let n = name(k, "a gamepad button")?;
                GamepadButton::from_name(n)
                    .ok_or_else(|| fail(k, format!("unknown gamepad button `{n}`")))
            };
            let (parsed, arity): (Vec<InputEvent>, usize) = match event {
                "key_down" => (vec![InputEvent::KeyDown(key(2)?)], 1),
                "key_up" => (vec![InputEvent::KeyUp(key(2)?)], 1),
                "mouse_move" => (
                    vec![InputEvent::MouseMove(DVec2::new(
                        number(2, "DX")?,
                        number(3, "DY")?,
                    ))],
                    2,
                ),
                "button_down" => (vec![InputEvent::ButtonDown(button(2)?)], 1),
                "button_up" => (vec![InputEvent::ButtonUp(button(2)?)], 1),
                "scroll" => (vec![InputEvent::Scroll(number(2, "DY")?)], 1),
                "gamepad_axis" => {
                    let n = name(2, "a gamepad axis")?;
                    let axis = GamepadAxis::from_name(n)
                        .ok_or_else(|| fail(2, format!("unknown gamepad axis `{n}`")))?;
                    (
                        vec![InputEvent::GamepadAxis(
                            axis,
                            number(3, "a value in -1..1")?,
                        )],
                        2,
                    )
                }
                "gamepad_button" => {
                    let b = pad(2)?;
                    (
                        vec![
                            InputEvent::GamepadButtonDown(b),
                            InputEvent::GamepadButtonUp(b),
                        ],
                        1,
                    )
                }
                "gamepad_button_down" => (vec![InputEvent::GamepadButtonDown(pad(2)?)], 1),
                "gamepad_button_up" => (vec![InputEvent::GamepadButtonUp(pad(2)?)], 1),
                other => return Err(fail(1, format!("unknown event `{other}`"))),
            };
            if words.len() > 2 + arity {
                return Err(fail(
                    2 + arity,
                    format!("unexpected `{}` after {event}", words[2 + arity].1),
                ));
            }
            events.extend(parsed.into_iter().map(|e| (time, e)));
        }
        events.sort_by(|a, b| a.0.total_cmp(&b.0));
        Ok(Script { events })
    }

    /// The events due by `time` that `next` has not delivered yet; advances `next`.
    pub fn due(&self, next: &mut usize, time: f64) -> &[(f64, InputEvent)] {
        let start = (*next).min(self.events.len());
        let end = start + self.events[start..].partition_point(|e| e.0 <= time);
        *next = end;
        &self.events[start..end]
    }
}

/// The words of `line` with their byte offsets.
fn words(line: &str) -> Vec<(usize, &str)> {
    let mut out = Vec::new();
    let mut start = None;
    for (i, c) in line.char_indices() {
        match (c.is_whitespace(), start) {
            (true, Some(s)) => {
                out.push((s, &line[s..i]));
                start = None;
            }
            (false, None) => start = Some(i),
            _ => {}
        }
    }
    if let Some(s) = start {
        out.push((s, &line[s..]));
    }
    out
}
