// ctrforce shape: the loaded shape of a CTR from any model; prints the tip, writes s,x,y,z.
#include <cstdio>

#include "command.hpp"
#include "ctrforce/io.hpp"
#include "ctrforce/simulation/shape.hpp"

namespace ctrforce::cli {

namespace {

struct ShapeArgs {
  std::string robot, alpha, beta, tip_force, out;
  std::string model = "cosserat";
  std::vector<std::string> point_forces, distributed_forces;
  bool all_equilibria = false, any_branch = false;
};

std::string stability_text(const ShapeResult& r) {
  if (!r.stability.computed) return "stability not tested";
  char text[120];
  std::snprintf(text, sizeof text, "%s, stability margin %.3g", r.stability.stable ? "stable" : "UNSTABLE",
                r.stability.margin);
  return text;
}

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
  const ShapeModelKind kind = parse_shape_model(a.model);
  if ((a.all_equilibria || a.any_branch) && kind != ShapeModelKind::Cosserat)
    throw InputError("--all-equilibria and --any-branch need --model cosserat (the only model with a stability test)");
  ShapeOptions options;
  options.cosserat.stable_branch = !a.any_branch;
  std::vector<ShapeResult> all;  // --all-equilibria: the search that chose r, listed
  const ShapeResult r = a.all_equilibria ? cosserat_shape_and_equilibria(robot, q, loads, options.cosserat, all)
                                         : compute_shape(kind, robot, q, loads, options);
  Output out(a.out);
  write_shape_csv(out.stream(), r.s, r.positions);
  out.check();
  std::ostream& info = out.is_stdout() ? std::cerr : std::cout;  // keep stdout pure CSV
  char line[300];
  std::snprintf(line, sizeof line, "tip [m]: %.9f %.9f %.9f  (model %s, residual %.1e 1/m, %s)", r.tip.x(), r.tip.y(),
                r.tip.z(), to_string(r.model), r.residual, stability_text(r).c_str());
  info << line << '\n';
  if (a.all_equilibria) {
    info << all.size() << " equilibria found (lowest energy first):\n";
    for (std::size_t k = 0; k < all.size(); ++k) {
      std::snprintf(line, sizeof line, "  %zu: tip [m] %.6f %.6f %.6f  energy %.6e J  %s", k + 1, all[k].tip.x(),
                    all[k].tip.y(), all[k].tip.z(), all[k].energy, stability_text(all[k]).c_str());
      info << line << '\n';
    }
  }
  return 0;
}

}  // namespace

Command add_shape(CLI::App& c) {
  auto args = std::make_shared<ShapeArgs>();
  c.add_option("--robot", args->robot, "Robot TOML file")->required();
  c.add_option("--alpha", args->alpha, "Tube rotations a1,a2,.. (rad), innermost first")->required();
  c.add_option("--beta", args->beta, "Exterior lengths b1,b2,.. (m), innermost first")->required();
  c.add_option("--tip-force", args->tip_force, "Tip force fx,fy,fz (N, base frame)");
  c.add_option("--point-force", args->point_forces, "Point force s,fx,fy,fz (m, N); repeatable");
  c.add_option("--distributed-force", args->distributed_forces,
               "Uniform force s0,s1,wx,wy,wz (m, N/m) on [s0,s1]; repeatable");
  c.add_option("--model", args->model, "cosserat (exact), pcs (paper sec. 3) or pcc (unloaded baseline)")
      ->check(CLI::IsMember({"cosserat", "pcs", "pcc"}));
  c.add_option("--out", args->out, "Shape CSV file (default or -: stdout)");
  c.add_flag("--all-equilibria", args->all_equilibria,
             "Also list every equilibrium the branch search finds, with its energy and stability (cosserat)");
  c.add_flag("--any-branch", args->any_branch,
             "Return the equilibrium Newton finds even if it is unstable (default: search for a stable one)");
  return {&c, [args] { return run(*args); }};
}

}  // namespace ctrforce::cli
