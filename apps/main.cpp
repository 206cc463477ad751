// ctrforce command-line tool (DESIGN §3). A thin shell: parse arguments, call the library,
// write files. No numerics here.
#include <cstdio>
#include <fstream>
#include <iostream>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "ctrforce/ctrforce.hpp"

namespace {

using namespace ctrforce;

struct ShapeArgs {
  std::string robot, alpha, beta, tip_force, out, model = "cosserat";
  std::vector<std::string> point_forces, distributed_forces;
};

Loads make_loads(const ShapeArgs& a, double robot_length) {
  Loads loads;
  if (!a.tip_force.empty()) {
    const auto f = parse_number_list(a.tip_force, "--tip-force", 3);
    loads.point_forces.push_back({robot_length, Eigen::Vector3d(f[0], f[1], f[2])});
  }
  for (const auto& text : a.point_forces) {
    const auto v = parse_number_list(text, "--point-force (s,fx,fy,fz)", 4);
    loads.point_forces.push_back({v[0], Eigen::Vector3d(v[1], v[2], v[3])});
  }
  for (const auto& text : a.distributed_forces) {
    const auto v = parse_number_list(text, "--distributed-force (s0,s1,wx,wy,wz)", 5);
    loads.distributed_forces.push_back({v[0], v[1], Eigen::Vector3d(v[2], v[3], v[4])});
  }
  return loads;
}

template <typename ShapeT>
int report_shape(const ShapeArgs& a, const ShapeT& shape, const Eigen::Vector3d& tip, double residual,
                 const char* residual_name) {
  std::ostream* tip_stream = &std::cout;
  if (a.out.empty()) {
    write_shape_csv(std::cout, shape);
    tip_stream = &std::cerr;  // keep stdout pure CSV
  } else {
    std::ofstream f(a.out);
    if (!f) throw InputError(a.out + ": cannot open for writing");
    write_shape_csv(f, shape);
    if (!f) throw InputError(a.out + ": write failed");
  }
  char line[200];
  std::snprintf(line, sizeof line, "tip [m]: %.9f %.9f %.9f  (model %s, %s %.1e)", tip.x(), tip.y(), tip.z(),
                a.model.c_str(), residual_name, residual);
  *tip_stream << line << '\n';
  return 0;
}

int run_shape(const ShapeArgs& a) {
  const Robot robot = load_robot(a.robot);
  const int n = robot.tube_count();
  const Actuation q(to_vector(parse_number_list(a.alpha, "--alpha", n)),
                    to_vector(parse_number_list(a.beta, "--beta", n)));
  q.validate(robot, "--alpha/--beta");
  const Loads loads = make_loads(a, q.robot_length());
  loads.validate(q.robot_length(), "loads");

  if (a.model == "cosserat") {
    CosseratSolver solver(robot);
    const CosseratResult r = solver.solve(q, loads);
    return report_shape(a, r, r.tip_position(), r.residual, "residual");
  }
  const PcsState r = a.model == "pcs" ? pcs_shape(robot, q, loads) : pcc_shape(robot, q, loads);
  return report_shape(a, r, r.tip, r.tau_L.size() ? r.tau_L.lpNorm<Eigen::Infinity>() : 0.0, "distal torsion");
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"ctrforce: shape and contact-force estimation for concentric tube robots"};
  app.require_subcommand(1);
  app.set_version_flag("--version", std::string(ctrforce::version()));

  ShapeArgs shape;
  CLI::App* cmd_shape = app.add_subcommand("shape", "Loaded shape of a CTR; prints the tip, writes s,x,y,z CSV");
  cmd_shape->add_option("--robot", shape.robot, "Robot TOML file")->required();
  cmd_shape->add_option("--alpha", shape.alpha, "Tube rotations a1,a2,.. (rad), innermost first")->required();
  cmd_shape->add_option("--beta", shape.beta, "Exterior lengths b1,b2,.. (m), innermost first")->required();
  cmd_shape->add_option("--tip-force", shape.tip_force, "Tip force fx,fy,fz (N, base frame)");
  cmd_shape->add_option("--point-force", shape.point_forces, "Point force s,fx,fy,fz (m, N); repeatable");
  cmd_shape->add_option("--distributed-force", shape.distributed_forces,
                        "Uniform force s0,s1,wx,wy,wz (m, N/m) on [s0,s1]; repeatable");
  cmd_shape->add_option("--model", shape.model, "cosserat (exact), pcs (paper sec. 3) or pcc (unloaded baseline)")
      ->check(CLI::IsMember({"cosserat", "pcs", "pcc"}));
  cmd_shape->add_option("--out", shape.out, "Shape CSV file (default: stdout)");

  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    std::cerr << "error: " << e.what() << " (run with --help)\n";
    return 2;
  }
  try {
    if (*cmd_shape) return run_shape(shape);
  } catch (const std::exception& e) {
    std::cerr << "error: " << e.what() << '\n';
    return 1;
  }
  return 0;
}
