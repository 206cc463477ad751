// ctrforce — the paper's simulation setting (Pourafzal et al., sec. 5.2): the Table 2 robot and
// the constant-tip-force scenario, built in (the demo runs them; tests keep them equal to
// robots/paper_table2.toml and scenarios/paper_constant_tip.toml).
#pragma once

#include "ctrforce/core/robot.hpp"

namespace ctrforce {

/// The paper's Table 2 three-tube simulation robot, with a tip sensor.
inline Robot paper_table2_robot() {
  Robot robot;
  robot.name = "three-tube simulation robot (paper, Table 2)";
  // outer and inner diameter, straight and curved length (m), E and G (Pa), precurvature (1/m)
  robot.tubes = {{0.515e-3, 0.385e-3, 0.165, 0.100, 70e9, 26.31e9, 6.46},
                 {0.76e-3, 0.55e-3, 0.105, 0.050, 70e9, 26.31e9, 6.2},
                 {0.9e-3, 0.8e-3, 0.085, 0.050, 70e9, 26.31e9, 5.0}};
  robot.sensor_fractions = {1.0};
  return robot;
}

/// The paper's constant-tip-force simulation (sec. 5.2) as a scenario file: its actuator path,
/// a tip force that gives the unloaded model a 25-35 % tip error, a tip sensor, no noise.
inline const char* paper_constant_tip_scenario_toml() {
  return R"toml(name = "paper sec. 5.2: constant tip force"
samples = 400
dt = 0.01
sensors = [1.0]
[path]
waypoints = [[0.7853981633974483, 0.0, 0.0, 0.2, 0.12, 0.06],
             [1.0471975511965976, 0.6283185307179586, -1.0471975511965976, 0.21, 0.14, 0.07]]
[[load]]
type = "tip"
force = [0.0, 0.03, 0.0]
)toml";
}

}  // namespace ctrforce
