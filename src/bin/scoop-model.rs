//! `scoop-model`: inspect, quantize and import policy model files.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, Subcommand};
use scoop_toss::mlp::DenseMlp;
use scoop_toss::model::{Model, ModelMeta, Role, Weights, rsl_rl};
use scoop_toss::quantize::{
    output_error, quantize_model, quantize_model_with, synthetic_observations, with_weight_digits,
};

/// Inspect, quantize and import Scoop-and-Toss policy model files
/// (self-describing safetensors: weights, scales, joint order, hash).
#[derive(Parser)]
#[command(version, about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Verify a model file and print what it holds.
    Inspect {
        /// The model file.
        file: PathBuf,
    },
    /// Quantize an f32 model file to int8 and report the output error on
    /// a set of observations.
    Quantize {
        /// The f32 model file.
        input: PathBuf,
        /// Where to write the int8 model file.
        output: PathBuf,
        /// Number of synthetic walking-robot observations to measure on.
        #[arg(long, default_value_t = 2000)]
        samples: usize,
        /// Seed of the observations.
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// The layers whose input gets two u8 digits (e.g. `0,2`), instead
        /// of the choice measured on the synthetic observations (the
        /// network input always, a hidden layer where it cuts the error).
        #[arg(long, value_delimiter = ',')]
        two_digit_inputs: Option<Vec<usize>>,
        /// The layers whose weights get a second int8 digit (e.g. `2`):
        /// for a layer whose rows hold a few weights far larger than the
        /// rest. One more pass over each such layer's weights.
        #[arg(long, value_delimiter = ',')]
        two_digit_weights: Vec<usize>,
    },
    /// Import the actor of an rsl_rl state dict saved as safetensors
    /// (`actor.0.weight`, `actor.0.bias`, `actor.2.*`, ...).
    ImportRslRl {
        /// The state dict (`safetensors.torch.save_file(policy.state_dict(), ...)`).
        input: PathBuf,
        /// Where to write the model file.
        output: PathBuf,
        /// The slot the network fills.
        #[arg(long, value_enum)]
        role: Role,
        /// Free text recorded in the file: where and how it was trained.
        #[arg(long, default_value = "imported from an rsl_rl state dict")]
        provenance: String,
    },
    /// Write an untrained, randomly initialized model (for wiring tests and
    /// benchmarks; its provenance says so).
    Init {
        /// Where to write the model file.
        output: PathBuf,
        /// The slot the network fills.
        #[arg(long, value_enum)]
        role: Role,
        /// Initialization seed.
        #[arg(long, default_value_t = 0)]
        seed: u64,
    },
}

fn main() -> ExitCode {
    match run(Cli::parse()) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("scoop-model: error: {e}");
            ExitCode::FAILURE
        }
    }
}

fn run(cli: Cli) -> anyhow::Result<()> {
    match cli.command {
        Command::Inspect { file } => {
            let m = Model::load(&file).map_err(|e| anyhow::anyhow!("{}: {e}", file.display()))?;
            println!("file:        {}", file.display());
            println!("role:        {}", m.meta.role.name());
            println!("precision:   {}", m.weights.precision());
            println!("dims:        {:?} (elu)", m.weights.dims());
            if let Weights::Int8(q) = &m.weights {
                println!("digits:      inputs {:?}, weights {:?} per layer", q.input_digits(), q.weight_digits());
            }
            println!("hash:        {}", m.content_hash()?);
            println!("provenance:  {}", m.meta.provenance);
            println!("obs clip:    {}", m.meta.obs.clip);
            println!("obs scale:   {:?}", m.meta.obs.scale);
            println!("action:      default pose + {} * action", m.meta.action_scale);
            match m.check_compatible(m.meta.role) {
                Ok(()) => println!("compatible:  yes (this robot's joint order, default pose, action scale)"),
                Err(e) => println!("compatible:  NO: {e}"),
            }
        }
        Command::Quantize { input, output, samples, seed, two_digit_inputs, two_digit_weights } => {
            let m = Model::load(&input).map_err(|e| anyhow::anyhow!("{}: {e}", input.display()))?;
            let obs = synthetic_observations(samples, seed);
            let q = match &two_digit_inputs {
                Some(layers) => quantize_model_with(&m, layers)?,
                None => quantize_model(&m, &obs)?,
            };
            let q = if two_digit_weights.is_empty() { q } else { with_weight_digits(&m, q, &two_digit_weights)? };
            let err = output_error(&m, &q, &obs)?;
            q.save(&output)?;
            println!("wrote {} ({})", output.display(), q.content_hash()?);
            println!(
                "int8 vs f32 over {} synthetic observations: max abs error {:.4}, mean {:.5} (largest f32 output {:.3})",
                err.samples, err.max, err.mean, err.reference_max
            );
        }
        Command::ImportRslRl { input, output, role, provenance } => {
            let m = rsl_rl::import_actor_file(&input, role, &provenance)
                .map_err(|e| anyhow::anyhow!("{}: {e}", input.display()))?;
            m.save(&output)?;
            println!("wrote {} ({:?}, {})", output.display(), m.weights.dims(), m.content_hash()?);
        }
        Command::Init { output, role, seed } => {
            let net = DenseMlp::random(&role.dims(), seed);
            let meta = ModelMeta::contract(role, format!("untrained: random initialization, seed {seed}"));
            let m = Model { meta, weights: Weights::F32(net) };
            m.save(&output)?;
            println!("wrote {} (untrained {} network, {})", output.display(), role.name(), m.content_hash()?);
        }
    }
    Ok(())
}
