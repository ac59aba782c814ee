//! `relume`: the command-line front end. Parses and validates arguments, runs a command, shows
//! progress, and turns library errors into one clear message, with advice about the flag that
//! changes the outcome, and a non-zero exit.

/// `eprintln!` that cannot panic. A message to a stderr whose reader has gone (`2>&1 | head`)
/// is dropped, and the run goes on to write its outputs: they, not the messages, are its work.
macro_rules! say {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        let _ = writeln!(std::io::stderr(), $($arg)*);
    }};
}

mod advice;
mod args;
mod commands;
mod demo;
mod inputs;
mod lighting;
mod memory;
mod outputs;
mod preview;
mod report;
mod stages;
mod values;
mod visibility;

use crate::args::{Command, HdrCommand, ProbeCommand};

/// The exit status of a run stopped by Ctrl-C or SIGTERM, as shells report SIGINT.
const INTERRUPTED: i32 = 130;

fn main() {
    let cli = args::Cli::parse_all();
    // Ctrl-C and SIGTERM: remove this run's temporary files and locks, then stop.
    let _ = ctrlc::set_handler(|| outputs::abandon(INTERRUPTED));
    let result = match cli.command {
        Command::Probe(ProbeCommand::Info(a)) => commands::probe::info(&a),
        Command::Probe(ProbeCommand::Convert(a)) => commands::probe::convert(&a),
        Command::Probe(ProbeCommand::FindBall(a)) => commands::balls::find(&a),
        Command::Probe(ProbeCommand::MergeBalls(a)) => commands::balls::merge(&a),
        Command::Hdr(HdrCommand::Merge(a)) => commands::hdr::merge(&a),
        Command::Prefilter(a) => commands::prefilter::run(&a),
        Command::Raster(a) => commands::raster::run(&a),
        Command::Delight(a) => commands::delight::run(&a),
        Command::Relight(a) => commands::relight::run(&a),
        Command::Render(a) => commands::render::run(&a),
        Command::Visibility(a) => commands::visibility::run(&a),
        Command::Asset(a) => commands::asset::run(&a),
        Command::Demo(a) => demo::run(&a),
    };
    if let Err(e) = result {
        // stdout's reader stopped early (`| head`): what it asked for, not a failure.
        if report::is_broken_pipe(&e) {
            return;
        }
        match advice::for_error(&e) {
            Some(hint) => say!("relume: error: {e:#}; {hint}"),
            None => say!("relume: error: {e:#}"),
        }
        std::process::exit(1);
    }
}
