//! `relume`: the command-line front end. Parses arguments, shows progress, and turns library
//! errors into one clear message and a non-zero exit.

mod args;
mod delight_cmd;
mod demo;
mod prefilter_cmd;
mod probe_cmd;
mod raster_cmd;
mod render_cmd;
mod report;

use clap::Parser;

fn main() {
    let cli = args::Cli::parse();
    let result = match cli.command {
        args::Command::Probe(args::ProbeCommand::Info(a)) => probe_cmd::info(&a),
        args::Command::Probe(args::ProbeCommand::Convert(a)) => probe_cmd::convert(&a),
        args::Command::Prefilter(a) => prefilter_cmd::run(&a),
        args::Command::Raster(a) => raster_cmd::run(&a),
        args::Command::Delight(a) => delight_cmd::run(&a),
        args::Command::Relight(a) => render_cmd::run_relight(&a),
        args::Command::Render(a) => render_cmd::run_render(&a),
        args::Command::Demo(a) => demo::run(&a),
    };
    if let Err(e) = result {
        eprintln!("relume: error: {e:#}");
        std::process::exit(1);
    }
}
