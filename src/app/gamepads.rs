//! Gamepads through gilrs, as the explorer's input events.

use super::input::{GamepadAxis, GamepadButton, InputEvent, InputState};

/// The gamepads gilrs sees; none where gilrs cannot start.
pub struct Gamepads(Option<gilrs::Gilrs>);

impl Gamepads {
    /// gilrs, or no gamepads (said on stderr) where it cannot start.
    pub fn new() -> Gamepads {
        match gilrs::Gilrs::new() {
            Ok(g) => Gamepads(Some(g)),
            Err(e) => {
                eprintln!("gamepads unavailable: {e}");
                Gamepads(None)
            }
        }
    }

    /// Applies the gamepads' events since the last poll to `input`; returns the messages of
    /// gamepads connected and disconnected.
    pub fn poll(&mut self, input: &mut InputState) -> Vec<String> {
        let Some(gilrs) = &mut self.0 else {
            return Vec::new();
        };
        let mut messages = Vec::new();
        while let Some(gilrs::Event { event, id, .. }) = gilrs.next_event() {
            use gilrs::EventType as E;
            let mapped = match event {
                E::ButtonPressed(b, _) => pad_button(b).map(InputEvent::GamepadButtonDown),
                E::ButtonReleased(b, _) => pad_button(b).map(InputEvent::GamepadButtonUp),
                E::ButtonChanged(gilrs::Button::LeftTrigger2, v, _) => Some(
                    InputEvent::GamepadAxis(GamepadAxis::LeftTrigger, f64::from(v)),
                ),
                E::ButtonChanged(gilrs::Button::RightTrigger2, v, _) => Some(
                    InputEvent::GamepadAxis(GamepadAxis::RightTrigger, f64::from(v)),
                ),
                E::AxisChanged(a, v, _) => {
                    pad_axis(a).map(|a| InputEvent::GamepadAxis(a, f64::from(v)))
                }
                E::Connected => {
                    messages.push(format!("gamepad connected: {}", gilrs.gamepad(id).name()));
                    None
                }
                E::Disconnected => {
                    messages.push("gamepad disconnected".to_string());
                    None
                }
                _ => None,
            };
            if let Some(e) = mapped {
                input.apply(e);
            }
        }
        messages
    }
}

fn pad_button(b: gilrs::Button) -> Option<GamepadButton> {
    use gilrs::Button as B;
    Some(match b {
        B::South => GamepadButton::A,
        B::East => GamepadButton::B,
        B::West => GamepadButton::X,
        B::North => GamepadButton::Y,
        B::LeftTrigger => GamepadButton::LeftBumper,
        B::RightTrigger => GamepadButton::RightBumper,
        B::DPadLeft => GamepadButton::DPadLeft,
        B::DPadRight => GamepadButton::DPadRight,
        B::DPadUp => GamepadButton::DPadUp,
        B::DPadDown => GamepadButton::DPadDown,
        B::Start => GamepadButton::Start,
        _ => return None,
    })
}

fn pad_axis(a: gilrs::Axis) -> Option<GamepadAxis> {
    use gilrs::Axis as A;
    Some(match a {
        A::LeftStickX => GamepadAxis::LeftX,
        A::LeftStickY => GamepadAxis::LeftY,
        A::RightStickX => GamepadAxis::RightX,
        A::RightStickY => GamepadAxis::RightY,
        _ => return None,
    })
}
