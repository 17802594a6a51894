//! `scoop-sim`: command-line entry to the simulator. One file per
//! subcommand (its arguments and its run); this file only dispatches.
//!
//! - `stand`, `bench`, `sweep`: the physics' own numbers (standing, speed,
//!   solver settings).
//! - `render`: an episode as an animated GIF; `urdf`: the URDF.
//! - `collect` (the main job), `serve`, `controller`: the simulator paired
//!   with the controller over iceoryx2; `mcap`: a flight recording as MCAP.
//! - `train`, `export`, `eval`: the PPO runs, model export and evaluation
//!   ([`scoop_sim::training::train`], [`scoop_sim::evaluation`]).

mod args;
mod bench;
mod collect;
mod controller;
mod mcap;
mod render;
mod serve;
mod stand;
mod sweep;
mod urdf;

use clap::{CommandFactory, FromArgMatches, Parser, Subcommand};

#[derive(Parser)]
#[command(about = "Scoop-and-Toss simulator")]
struct Cli {
    #[command(subcommand)]
    cmd: Cmd,
}

#[derive(Subcommand)]
enum Cmd {
    /// Stand at the default pose and report height, tilt, drift.
    Stand(stand::Args),
    /// Physics / policy steps per second.
    Bench(bench::Args),
    /// Record a scripted scoop-and-toss swing and write an animated GIF.
    Render(render::Args),
    /// Solver iterations x link armature sweep: stand and toss numbers.
    Sweep,
    /// The main job: a controller process paired with the simulator over
    /// iceoryx2, collecting cubes scattered within 5 m (the paper's
    /// multi-object experiment: 100 s per episode).
    Collect(collect::Args),
    /// The simulator as the robot side of the iceoryx2 link (pair it with
    /// `scoop-controller run`).
    Serve(serve::Args),
    /// Run the controller loop (the same code as `scoop-controller run`,
    /// lockstep, event wake-up); `collect` starts it as its own process.
    Controller(controller::Args),
    /// Convert a flight recording (`collect --record`, `scoop-controller run
    /// --record`) into an MCAP file for Foxglove or any MCAP reader.
    Mcap(mcap::Args),
    /// Write the URDF generated from the model.
    Urdf(urdf::Args),
    /// Train an expert with PPO (resumable; Ctrl-C checkpoints and exits).
    Train(Box<scoop_sim::training::train::TrainCli>),
    /// Export a task's latest checkpoint into models/ (f32, int8, card).
    Export(scoop_sim::training::train::ExportCli),
    /// Evaluate an expert (f32 and int8 through the runtime's kernels).
    Eval(scoop_sim::evaluation::EvalCli),
}

fn main() -> std::process::ExitCode {
    // The subcommand's name as clap knows it, for the error line.
    let matches = Cli::command().get_matches();
    let name = matches.subcommand_name().unwrap_or("scoop-sim").to_string();
    let cmd = Cli::from_arg_matches(&matches).unwrap_or_else(|e| e.exit()).cmd;
    let result: anyhow::Result<()> = match cmd {
        Cmd::Stand(a) => {
            stand::run(a);
            Ok(())
        }
        Cmd::Bench(a) => {
            bench::run(a);
            Ok(())
        }
        Cmd::Render(a) => render::run(a),
        Cmd::Sweep => {
            sweep::run();
            Ok(())
        }
        Cmd::Collect(a) => collect::run(a),
        Cmd::Serve(a) => serve::run(a),
        Cmd::Controller(a) => controller::run(a),
        Cmd::Mcap(a) => mcap::run(a),
        Cmd::Urdf(a) => urdf::run(a),
        Cmd::Train(a) => scoop_sim::training::train::run_train(&a).map_err(Into::into),
        Cmd::Export(a) => scoop_sim::training::train::run_export(&a).map_err(Into::into),
        Cmd::Eval(a) => scoop_sim::evaluation::run_eval(&a).map_err(Into::into),
    };
    match result {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            // The errors name their causes themselves (`{:#}` would repeat them).
            eprintln!("scoop-sim {name}: {e}");
            std::process::ExitCode::FAILURE
        }
    }
}
