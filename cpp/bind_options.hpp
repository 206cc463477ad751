// Binding of an options struct from its option table (schema/options.hpp): every plain field
// becomes a read-write property whose docstring gives its unit, rule and default. Choice
// fields are bound next to their enum by the caller.
#pragma once

#include <deque>
#include <string>
#include <variant>

#include <pybind11/pybind11.h>

#include "ctrforce/schema/options.hpp"

namespace ctrforce::python {

template <typename Options, typename Class>
void bind_option_fields(Class& cls) {
  static std::deque<std::string> docs;  // pybind11 keeps the pointers
  const Options defaults{};
  for (const auto& f : Options::fields()) {
    std::string allowed = f.is_bool() ? "true or false" : f.bound.describe();
    docs.push_back(f.doc + (f.unit.empty() ? "" : " [" + f.unit + "]") + "; " + allowed + "; default " +
                   f.format(defaults));
    std::visit(
        [&](const auto& m) {
          using M = std::decay_t<decltype(m)>;
          if constexpr (!std::is_same_v<M, schema::Choice<Options>>)
            cls.def_readwrite(f.name.c_str(), m, docs.back().c_str());
        },
        f.member);
  }
  // Choice options by the names of the options files ("iekf"): an unknown name is an
  // InputError (ValueError) listing the valid ones, never a silent default.
  cls.def(
      "set_choice",
      [](Options& o, const std::string& key, const std::string& value) {
        schema::set_choice(Options::fields(), key, value, key, o);
      },
      pybind11::arg("key"), pybind11::arg("value"),
      "Set a choice option by its name in options files, e.g. set_choice(\"method\", \"kpcs\"); "
      "InputError for an unknown key or name");
  cls.def("__repr__", [](const Options& o) {
    std::string out = pybind11::str(pybind11::type::of(pybind11::cast(o)).attr("__name__"));
    out += "(";
    bool first = true;
    for (const auto& f : Options::fields()) {
      std::string value = f.format(o);
      if (f.is_bool()) value = value == "true" ? "True" : "False";  // Python, not TOML
      out += (first ? "" : ", ") + f.name + "=" + value;
      first = false;
    }
    return out + ")";
  });
}

}  // namespace ctrforce::python
