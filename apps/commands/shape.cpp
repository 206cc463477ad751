// ctrforce shape: the loaded shape of a CTR from any model; prints the tip, writes s,x,y,z.
#include <cstdio>

#include "command.hpp"
#include "ctrforce/io.hpp"
#include "ctrforce/shape.hpp"

namespace ctrforce::cli {

namespace {

struct ShapeArgs {
  std::string robot, alpha, beta, tip_force, out;
  std::string model = "cosserat";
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

int run(const ShapeArgs& a) {
  const Robot robot = load_robot(a.robot);
  const int n = robot.tube_count();
  const Actuation q(to_vector(parse_number_list(a.alpha, "--alpha", n)),
                    to_vector(parse_number_list(a.beta, "--beta", n)));
  q.validate(robot, "--alpha/--beta");
  const Loads loads = make_loads(a, q.robot_length());
  loads.validate(q.robot_length(), "loads");
  const ShapeResult r = compute_shape(parse_shape_model(a.model), robot, q, loads);
  Output out(a.out);
  write_shape_csv(out.stream(), r.s, r.positions);
  out.check();
  char line[200];
  std::snprintf(line, sizeof line, "tip [m]: %.9f %.9f %.9f  (model %s, residual %.1e 1/m)", r.tip.x(), r.tip.y(),
                r.tip.z(), to_string(r.model), r.residual);
  (out.is_stdout() ? std::cerr : std::cout) << line << '\n';  // keep stdout pure CSV
  return 0;
}

}  // namespace

Command register_shape(CLI::App& parent) {
  auto args = std::make_shared<ShapeArgs>();
  CLI::App* c = parent.add_subcommand("shape", "Loaded shape of a CTR; prints the tip, writes s,x,y,z CSV");
  c->add_option("--robot", args->robot, "Robot TOML file")->required();
  c->add_option("--alpha", args->alpha, "Tube rotations a1,a2,.. (rad), innermost first")->required();
  c->add_option("--beta", args->beta, "Exterior lengths b1,b2,.. (m), innermost first")->required();
  c->add_option("--tip-force", args->tip_force, "Tip force fx,fy,fz (N, base frame)");
  c->add_option("--point-force", args->point_forces, "Point force s,fx,fy,fz (m, N); repeatable");
  c->add_option("--distributed-force", args->distributed_forces,
                "Uniform force s0,s1,wx,wy,wz (m, N/m) on [s0,s1]; repeatable");
  c->add_option("--model", args->model, "cosserat (exact), pcs (paper sec. 3) or pcc (unloaded baseline)")
      ->check(CLI::IsMember({"cosserat", "pcs", "pcc"}));
  c->add_option("--out", args->out, "Shape CSV file (default or -: stdout)");
  return {c, [args] { return run(*args); }};
}

}  // namespace ctrforce::cli
