//! `scoop-controller joystick`: the paper's interactive experiment from a
//! keyboard (or a script). Publishes `robot/teleop` at 50 Hz for a
//! controller in the joystick mode: the stick direction steers the approach
//! expert toward a point 1 m away, the scoop button collects the nearest
//! object within 1 m (or runs scoop_toss in place when none is that near).
//!
//! Keys: w/a/s/d or arrows set the stick (forward, left, back, right),
//! x centres it, space toggles the scoop button (a terminal reports no key
//! releases), t/g/h/p/k request the teleop / auto / hold / passive / sit
//! mode, q or Esc quits.

use std::time::{Duration, Instant};

use crossterm::event::{self, Event, KeyCode, KeyEventKind, KeyModifiers};
use scoop_toss::ipc::{TeleopPort, publish};
use scoop_toss::messages::{ServiceNames, TeleopMsg};

/// Teleop publishing period (the control rate).
const PERIOD: Duration = Duration::from_millis(20);

/// Messages that repeat a mode request: the controller reads only the
/// newest teleop sample each tick, so one message could be overtaken, and
/// a request repeated for ever would undo a fault's damping at once.
const REQUEST_REPEATS: u32 = 10;

/// Mode request codes of `TeleopMsg::mode_request` (see
/// `ModeRequest::from_code`).
const PASSIVE: u32 = 1;
const HOLD: u32 = 2;
const AUTO: u32 = 3;
const TELEOP: u32 = 4;
const SIT: u32 = 7;

/// A scripted session: a fixed stick, the button from a time on.
pub struct Script {
    /// Stick direction.
    pub stick: [f32; 2],
    /// Hold the scoop button from this time on, s.
    pub scoop_after: Option<f32>,
    /// Length, s.
    pub seconds: f32,
}

/// Applies a key to the teleop state; `false` to quit.
fn apply_key(code: KeyCode, mods: KeyModifiers, msg: &mut TeleopMsg) -> bool {
    match code {
        KeyCode::Char('w') | KeyCode::Up => msg.stick = [1.0, 0.0],
        KeyCode::Char('s') | KeyCode::Down => msg.stick = [-1.0, 0.0],
        KeyCode::Char('a') | KeyCode::Left => msg.stick = [0.0, 1.0],
        KeyCode::Char('d') | KeyCode::Right => msg.stick = [0.0, -1.0],
        KeyCode::Char('x') => msg.stick = [0.0, 0.0],
        KeyCode::Char(' ') => msg.scoop_button ^= 1,
        KeyCode::Char('t') => msg.mode_request = TELEOP,
        KeyCode::Char('g') => msg.mode_request = AUTO,
        KeyCode::Char('h') => msg.mode_request = HOLD,
        KeyCode::Char('p') => msg.mode_request = PASSIVE,
        KeyCode::Char('k') => msg.mode_request = SIT,
        KeyCode::Char('c') if mods.contains(KeyModifiers::CONTROL) => return false,
        KeyCode::Char('q') | KeyCode::Esc => return false,
        _ => {}
    }
    true
}

/// Runs the joystick on `prefix`: from the keyboard, or `script`.
pub fn run(prefix: &str, script: Option<Script>) -> anyhow::Result<()> {
    let port = TeleopPort::open("scoop-joystick", &ServiceNames::new(prefix))?;
    // The first message asks for the joystick mode.
    let mut msg = TeleopMsg { mode_request: TELEOP, ..TeleopMsg::IDLE };
    let mut repeats = (0, REQUEST_REPEATS);
    let mut send = |msg: &mut TeleopMsg| -> anyhow::Result<()> {
        msg.sequence += 1;
        let r = publish(&port.teleop, *msg).map_err(|e| anyhow::anyhow!("teleop publish: {e}"));
        // A new request restarts the count; the state (stick, button) goes
        // out every period.
        if msg.mode_request != repeats.0 {
            repeats = (msg.mode_request, REQUEST_REPEATS);
        }
        repeats.1 = repeats.1.saturating_sub(1);
        if repeats.1 == 0 {
            msg.mode_request = 0;
            repeats.0 = 0;
        }
        r
    };
    let t0 = Instant::now();
    let mut next = Instant::now();
    let wait = |next: &mut Instant| {
        *next += PERIOD;
        std::thread::sleep(next.saturating_duration_since(Instant::now()));
    };
    if let Some(s) = script {
        msg.stick = s.stick;
        while t0.elapsed().as_secs_f32() < s.seconds {
            msg.scoop_button = s.scoop_after.is_some_and(|t| t0.elapsed().as_secs_f32() >= t) as u32;
            send(&mut msg)?;
            wait(&mut next);
        }
    } else {
        crossterm::terminal::enable_raw_mode()
            .map_err(|e| anyhow::anyhow!("keyboard: {e} (use --stick for a script)"))?;
        print!("joystick on {prefix}/robot/teleop: w/a/s/d steer, x centre, space scoop, t/g/h/p/k mode, q quit\r\n");
        let keyboard = (|| -> anyhow::Result<()> {
            loop {
                while event::poll(Duration::ZERO)? {
                    if let Event::Key(k) = event::read()?
                        && k.kind != KeyEventKind::Release
                        && !apply_key(k.code, k.modifiers, &mut msg)
                    {
                        return Ok(());
                    }
                }
                send(&mut msg)?;
                print!(
                    "\rstick [{:+.0}, {:+.0}]  scoop button {}   ",
                    msg.stick[0],
                    msg.stick[1],
                    if msg.scoop_button != 0 { "ON " } else { "off" }
                );
                let _ = std::io::Write::flush(&mut std::io::stdout());
                wait(&mut next);
            }
        })();
        let _ = crossterm::terminal::disable_raw_mode();
        println!();
        keyboard?;
    }
    // Leave the robot standing still: stick centred, button released.
    msg = TeleopMsg { sequence: msg.sequence, ..TeleopMsg::IDLE };
    send(&mut msg)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn keys_set_the_stick_button_and_mode() {
        let mut m = TeleopMsg::IDLE;
        assert!(apply_key(KeyCode::Char('w'), KeyModifiers::NONE, &mut m));
        assert_eq!(m.stick, [1.0, 0.0]);
        apply_key(KeyCode::Left, KeyModifiers::NONE, &mut m);
        assert_eq!(m.stick, [0.0, 1.0]);
        apply_key(KeyCode::Char(' '), KeyModifiers::NONE, &mut m);
        assert_eq!(m.scoop_button, 1);
        apply_key(KeyCode::Char(' '), KeyModifiers::NONE, &mut m);
        assert_eq!(m.scoop_button, 0);
        apply_key(KeyCode::Char('g'), KeyModifiers::NONE, &mut m);
        assert_eq!(m.mode_request, AUTO);
        assert!(!apply_key(KeyCode::Char('q'), KeyModifiers::NONE, &mut m));
        assert!(!apply_key(KeyCode::Char('c'), KeyModifiers::CONTROL, &mut m));
    }
}
