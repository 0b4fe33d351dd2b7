//! How `hil spy` watches an LCM network with a [`Spy`]: it listens, and prints the table once,
//! prints it again every second as plain lines, or keeps it on a screen of its own.
//!
//! - [`Mode::Once`]: listens for the given time, then prints one table (for scripts).
//! - [`Mode::Lines`]: prints the table every [`LINES_PERIOD`], a blank line before each, until
//!   the time is up or an interrupt.
//! - [`Mode::Screen`] (a terminal on both ends): the terminal's alternate screen in raw mode,
//!   the table redrawn every [`SCREEN_PERIOD`] within the terminal's width and height, until
//!   `q`, Esc or Ctrl-C, the time or an interrupt; the terminal is restored however it ends.

use std::cell::RefCell;
use std::io::{self, Write};
use std::rc::Rc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use crossterm::event::{self, Event, KeyCode, KeyEvent, KeyEventKind, KeyModifiers};
use crossterm::{cursor, execute, queue, terminal};
use dcm_msgs::{Transport, TransportError};

use crate::spy::Spy;

/// How often plain lines are printed.
pub const LINES_PERIOD: Duration = Duration::from_secs(1);
/// How often the screen is redrawn.
pub const SCREEN_PERIOD: Duration = Duration::from_millis(500);
/// The longest a key or an interrupt waits to be noticed.
const TICK: Duration = Duration::from_millis(50);

/// How the table is shown.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Mode {
    Once,
    Lines,
    Screen,
}

/// Watching failed.
#[derive(Debug, thiserror::Error)]
pub enum WatchError {
    #[error(transparent)]
    Transport(#[from] TransportError),
    #[error("the terminal")]
    Terminal(#[from] io::Error),
}

/// Watches `lcm` (which feeds `spy`) as `mode` says, for `limit` if given (else until stopped),
/// printing to standard output; `interrupted` stops it (Ctrl-C outside raw mode).
pub fn watch(
    lcm: &mut Transport,
    spy: &Rc<RefCell<Spy>>,
    mode: Mode,
    limit: Option<Duration>,
    interrupted: &AtomicBool,
) -> Result<(), WatchError> {
    let end = limit.map(|l| Instant::now() + l);
    let over = || interrupted.load(Ordering::SeqCst) || end.is_some_and(|e| Instant::now() >= e);
    match mode {
        Mode::Once => {
            listen(lcm, end, &over)?;
            print(&spy.borrow().table(Instant::now(), None))?;
        }
        Mode::Lines => {
            while !over() {
                listen(lcm, Some(Instant::now() + LINES_PERIOD), &over)?;
                println!();
                print(&spy.borrow().table(Instant::now(), None))?;
            }
        }
        Mode::Screen => {
            let _screen = Screen::enter()?;
            let mut quit = false;
            while !quit && !over() {
                draw(&spy.borrow())?;
                let next = Instant::now() + SCREEN_PERIOD;
                while !quit && !over() && Instant::now() < next {
                    listen(lcm, Some((Instant::now() + TICK).min(next)), &over)?;
                    quit = quit_key()?;
                }
            }
        }
    }
    Ok(())
}

/// Dispatches messages until `until` (if any) or `over()`.
fn listen(
    lcm: &mut Transport,
    until: Option<Instant>,
    over: &impl Fn() -> bool,
) -> Result<(), TransportError> {
    loop {
        let now = Instant::now();
        if over() || until.is_some_and(|u| now >= u) {
            return Ok(());
        }
        let wait = until.map_or(TICK, |u| (u - now).min(TICK));
        lcm.handle_timeout(wait)?;
    }
}

fn print(lines: &[String]) -> io::Result<()> {
    let mut out = io::stdout().lock();
    for line in lines {
        writeln!(out, "{line}")?;
    }
    out.flush()
}

/// Whether `q`, Esc or Ctrl-C is waiting (other keys are taken and ignored).
fn quit_key() -> io::Result<bool> {
    while event::poll(Duration::ZERO)? {
        if let Event::Key(KeyEvent {
            code,
            modifiers,
            kind: KeyEventKind::Press,
            ..
        }) = event::read()?
        {
            let ctrl_c = code == KeyCode::Char('c') && modifiers.contains(KeyModifiers::CONTROL);
            if ctrl_c || matches!(code, KeyCode::Char('q') | KeyCode::Esc) {
                return Ok(true);
            }
        }
    }
    Ok(false)
}

/// The table on the whole screen, within its width and height.
fn draw(spy: &Spy) -> io::Result<()> {
    let (width, height) = terminal::size()?;
    let mut lines = spy.table(Instant::now(), Some(usize::from(width)));
    let footer = format!(
        "rates and jitter over the last {:.0} s; q, Esc or Ctrl-C quits",
        spy.window().as_secs_f64()
    );
    lines.truncate(usize::from(height.saturating_sub(2)));
    let mut out = io::stdout().lock();
    queue!(
        out,
        cursor::MoveTo(0, 0),
        terminal::Clear(terminal::ClearType::All)
    )?;
    lines.push(String::new());
    lines.push(footer.chars().take(usize::from(width)).collect());
    // No line break after the last line: on the bottom row it would scroll the screen.
    write!(out, "{}", lines.join("\r\n"))?;
    out.flush()
}

/// The terminal in raw mode on its alternate screen, the cursor hidden, until dropped.
struct Screen;

impl Screen {
    fn enter() -> io::Result<Self> {
        terminal::enable_raw_mode()?;
        let screen = Screen;
        execute!(io::stdout(), terminal::EnterAlternateScreen, cursor::Hide)?;
        Ok(screen)
    }
}

impl Drop for Screen {
    fn drop(&mut self) {
        // Restoring is best effort: there is nowhere to report a failure to.
        let _ = execute!(io::stdout(), cursor::Show, terminal::LeaveAlternateScreen);
        let _ = terminal::disable_raw_mode();
    }
}
