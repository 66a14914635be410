//! Command-line parsing and dispatch.

mod compare;
mod reproduce;
mod simulate;

use clap::{Parser, Subcommand};

use arm8r::rcl::ros_args::{ParamSource, RosArgs};
use arm8r::{ArmDesign, DesignAcceleration, Error};

#[derive(Parser, Debug)]
#[command(
    name = "arm8r",
    version,
    about = "Obstacle-avoiding control of a redundant planar arm, as a ROS 2 node"
)]
pub struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Run the ROS 2 node (the default with no subcommand: the embedded default scenario).
    Node(NodeArgs),
    /// Print a URDF for a planar arm, its acceleration limits or its figures (the default
    /// arm is urdf/arm8r.urdf, config/joint_limits.yaml).
    Urdf(UrdfArgs),
    /// Run one scenario offline and print a summary.
    Simulate(Box<simulate::SimulateArgs>),
    /// Rerun the study's Table 2 (TPRR) and Table 3 (APF) beside the paper's figures.
    Reproduce(reproduce::ReproduceArgs),
    /// Run every controller on many random scenes and compare the figures.
    Compare(compare::CompareArgs),
}

/// The node's own options; everything else is rcl's, after `--ros-args` (`-r`/`--remap`,
/// `-p`/`--param`, `--params-file`, `--log-level`, ...), as for any ROS 2 node.
#[derive(clap::Args, Debug)]
#[command(
    after_help = "ROS arguments: arm8r node --ros-args -r __ns:=/left -p rate_hz:=50.0 \
    --params-file F.yaml --log-level debug [--]"
)]
struct NodeArgs {
    /// ROS 2 parameter file (`/**:` or the node's name → `ros__parameters:`), layered
    /// over the node's defaults (config/default.yaml); repeatable, later wins. The same as
    /// `--ros-args --params-file FILE` placed before the other ROS arguments.
    #[arg(long)]
    params_file: Vec<std::path::PathBuf>,
}

/// The most joints `arm8r urdf` builds: far past any arm, and a bound before anything is
/// allocated for them.
/// As many joints as the node reads back ([`arm8r::MAX_URDF_JOINTS`]): no `urdf` output
/// that `urdf:=` would refuse.
const MAX_DOF: u64 = arm8r::MAX_URDF_JOINTS as u64;

#[derive(clap::Args, Debug)]
struct UrdfArgs {
    /// Number of revolute joints, 1 to 128 (default 8, or one per link length).
    #[arg(long, value_parser = clap::value_parser!(u64).range(1..=MAX_DOF))]
    dof: Option<u64>,
    /// Link lengths [m], comma-separated (default: 1 m each).
    #[arg(long, value_delimiter = ',')]
    link_lengths: Option<Vec<f64>>,
    /// Velocity limit of every joint [rad/s].
    #[arg(long, default_value_t = 1.5)]
    velocity_limit: f64,
    /// Mass per metre of every link [kg/m]; each link's inertia is its collision box's.
    #[arg(long, default_value_t = arm8r::DEFAULT_DENSITY, value_name = "KG_PER_M")]
    density: f64,
    /// Acceleration limits [rad/s²]: one for every joint, or one per joint, comma-separated.
    #[arg(long, value_delimiter = ',', conflicts_with = "tool_acceleration")]
    acceleration_limit: Option<Vec<f64>>,
    /// Acceleration limits from a profile: joint j's is this [m/s²] over its distance to the
    /// tool, stretched out, rounded down to 2 digits (the default profile).
    #[arg(long, default_value_t = arm8r::DEFAULT_TOOL_ACCELERATION, value_name = "M_PER_S2")]
    tool_acceleration: f64,
    /// Effort = this × the torque for every joint at its acceleration limit at once,
    /// stretched out (≥ 1).
    #[arg(long, default_value_t = arm8r::DEFAULT_EFFORT_MARGIN)]
    effort_margin: f64,
    /// Print the arm's figures (masses, inertias, limits, torques) as a Markdown table.
    #[arg(long, conflicts_with = "joint_limits")]
    summary: bool,
    /// Print the acceleration limits as a parameter file (MoveIt's joint_limits.yaml layout).
    #[arg(long)]
    joint_limits: bool,
}

impl UrdfArgs {
    /// The design these flags describe.
    fn design(self) -> Result<(ArmDesign, bool, bool), Error> {
        let lengths = match (self.link_lengths, self.dof) {
            (Some(l), Some(dof)) if l.len() as u64 != dof => {
                return Err(Error::config(
                    "--link-lengths",
                    format!("{} lengths for --dof {dof}", l.len()),
                ))
            }
            (Some(l), _) if l.len() as u64 > MAX_DOF => {
                return Err(Error::config(
                    "--link-lengths",
                    format!("{} lengths; at most {MAX_DOF}", l.len()),
                ))
            }
            (Some(l), _) => l,
            (None, dof) => vec![1.0; dof.unwrap_or(8) as usize],
        };
        let acceleration = match self.acceleration_limit {
            Some(a) if a.len() == 1 => DesignAcceleration::PerJoint(vec![a[0]; lengths.len()]),
            Some(a) => DesignAcceleration::PerJoint(a),
            None => DesignAcceleration::ToolProfile(self.tool_acceleration),
        };
        let design = ArmDesign {
            link_lengths: lengths,
            velocity_limit: self.velocity_limit,
            density: self.density,
            acceleration,
            effort_margin: self.effort_margin,
        };
        Ok((design, self.summary, self.joint_limits))
    }
}

/// Runs the command; `ros` are the ROS arguments [`arm8r::rcl::ros_args::parse`] took
/// off the command line before clap saw it (only the node takes any).
pub fn run(cli: Cli, mut ros: RosArgs) -> Result<(), Error> {
    match cli.command {
        None => arm8r::node::run(ros),
        Some(Command::Node(a)) => {
            let files = a.params_file.into_iter().map(ParamSource::File);
            ros.params.splice(0..0, files);
            arm8r::node::run(ros)
        }
        Some(_) if ros != RosArgs::default() => Err(Error::input(
            "--ros-args",
            "ROS arguments only apply to the node (`arm8r node --ros-args ...`)",
        )),
        Some(Command::Urdf(a)) => {
            let (design, summary, joint_limits) = a.design()?;
            let arm = design.build()?;
            if summary {
                print!("{}", arm.summary_markdown());
            } else if joint_limits {
                print!("{}", arm.joint_limits_yaml());
            } else {
                print!("{}", arm.urdf());
            }
            Ok(())
        }
        Some(Command::Simulate(a)) => simulate::run(*a),
        Some(Command::Reproduce(a)) => reproduce::run(a),
        Some(Command::Compare(a)) => compare::run(a),
    }
}

/// A comma-separated list of numbers on the command line ("x,y", "x,y,r", degrees...).
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct List(pub Vec<f64>);

/// Parses a [`List`] for clap.
pub(crate) fn parse_list(s: &str) -> Result<List, String> {
    s.split(',')
        .map(|p| {
            p.trim()
                .parse::<f64>()
                .map_err(|_| format!("'{p}' is not a number"))
        })
        .collect::<Result<_, _>>()
        .map(List)
}
