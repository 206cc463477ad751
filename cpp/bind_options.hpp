// Binding of an options struct from its option table (schema/options.hpp): every plain field
// becomes a read-write property whose docstring gives its unit, rule and default, and whose
// setter applies the table's rule (InputError naming the struct, the key and the rule). `set`,
// `to_dict`, `from_dict` and pickling go through the same table. Choice fields are bound next
// to their enum by the caller; `set` and the dicts take them by their names in options files.
#pragma once

#include <deque>
#include <string>
#include <variant>

#include <pybind11/pybind11.h>

#include "ctrforce/core/errors.hpp"
#include "ctrforce/schema/options.hpp"

namespace ctrforce::python {

namespace options_detail {

namespace py = pybind11;

inline std::string repr_of(py::handle v) { return py::repr(v).cast<std::string>(); }

/// Sets field f of o from a Python value of the field's kind; InputError naming `where`, the
/// key, the expected kind and the value otherwise. The rule is checked by the caller.
template <typename Options>
void set_field(Options& o, const schema::Field<Options>& f, py::handle v, const std::string& where) {
  const std::string key = where + ": " + f.name;
  const std::string type = Py_TYPE(v.ptr())->tp_name;
  const bool is_bool = PyBool_Check(v.ptr()) || type == "numpy.bool_" || type == "numpy.bool";
  const bool is_integer = !is_bool && PyIndex_Check(v.ptr());
  const bool is_real = !is_bool && (is_integer || PyFloat_Check(v.ptr()) || py::hasattr(v, "__float__")) &&
                       !PyComplex_Check(v.ptr()) && !py::isinstance<py::str>(v);
  std::visit(
      [&](const auto& m) {
        using M = std::decay_t<decltype(m)>;
        if constexpr (std::is_same_v<M, schema::Choice<Options>>) {
          if (!py::isinstance<py::str>(v)) throw InputError(key + " takes one of its names (a str), got " + repr_of(v));
          schema::set_choice(Options::fields(), f.name, v.cast<std::string>(), where, o);
        } else if constexpr (std::is_same_v<M, bool Options::*>) {
          if (!is_bool) throw InputError(key + " must be True or False, got " + repr_of(v));
          o.*m = v.cast<bool>();
        } else if constexpr (std::is_same_v<M, double Options::*>) {
          if (!is_real) throw InputError(key + " must be a number, got " + repr_of(v));
          o.*m = py::float_(py::reinterpret_borrow<py::object>(v)).cast<double>();
        } else {
          if (!is_integer) throw InputError(key + " must be an integer, got " + repr_of(v));
          const double x = py::float_(py::reinterpret_borrow<py::object>(v)).cast<double>();
          if (!f.bound.holds(x))  // before the narrowing conversion
            throw InputError(key + " = " + repr_of(v) + " must be an integer " + f.bound.describe());
          o.*m = static_cast<std::remove_reference_t<decltype(o.*m)>>(v.cast<long long>());
        }
      },
      f.member);
}

/// f of o as a Python value (a choice by its name).
template <typename Options>
py::object get_field(const Options& o, const schema::Field<Options>& f) {
  return std::visit(
      [&](const auto& m) -> py::object {
        using M = std::decay_t<decltype(m)>;
        if constexpr (std::is_same_v<M, schema::Choice<Options>>)
          return py::str(m.names.at(m.get(o)));
        else
          return py::cast(o.*m);
      },
      f.member);
}

template <typename Options>
const schema::Field<Options>& field_named(const std::string& key, const std::string& where) {
  const schema::Field<Options>* f = schema::find_field(Options::fields(), key);
  if (f) return *f;
  std::string keys;
  for (const auto& g : Options::fields()) keys += (keys.empty() ? "" : ", ") + g.name;
  throw InputError(where + ": unknown key '" + key + "' (keys: " + keys + ")");
}

/// o with key set to v, the rule checked: o itself is untouched on any error.
template <typename Options>
void assign(Options& o, const std::string& key, py::handle v, const std::string& where) {
  const schema::Field<Options>& f = field_named<Options>(key, where);
  Options copy = o;
  set_field(copy, f, v, where);
  f.check(copy, where);
  o = copy;
}

template <typename Options>
Options from_dict(const py::dict& d, const std::string& where) {
  Options o;
  for (const auto& item : d) {
    const py::handle k = item.first, v = item.second;
    if (!py::isinstance<py::str>(k)) throw InputError(where + ": keys are option names (str), got " + repr_of(k));
    assign(o, py::cast<std::string>(k), v, where);
  }
  return o;
}

template <typename Options>
py::dict to_dict(const Options& o) {
  py::dict d;
  for (const auto& f : Options::fields()) d[py::str(f.name)] = get_field(o, f);
  return d;
}

}  // namespace options_detail

template <typename Options, typename Class>
void bind_option_fields(Class& cls) {
  namespace py = pybind11;
  namespace od = options_detail;
  static std::deque<std::string> docs;  // pybind11 keeps the pointers
  static const std::string name = py::str(cls.attr("__name__"));
  const Options defaults{};
  for (const auto& f : Options::fields()) {
    std::string allowed = f.is_bool() ? "true or false" : f.bound.describe();
    docs.push_back(f.doc + (f.unit.empty() ? "" : " [" + f.unit + "]") + "; " + allowed + "; default " +
                   f.format(defaults));
    std::visit(
        [&](const auto& m) {
          using M = std::decay_t<decltype(m)>;
          if constexpr (!std::is_same_v<M, schema::Choice<Options>>) {
            const std::string key = f.name;
            cls.def_property(
                key.c_str(), [m](const Options& o) { return o.*m; },
                [key](Options& o, py::handle v) { od::assign(o, key, v, name); }, docs.back().c_str());
          }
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
      py::arg("key"), py::arg("value"),
      "Set a choice option by its name in options files, e.g. set_choice(\"method\", \"kpcs\"); "
      "InputError for an unknown key or name");
  cls.def(
      "set", [](Options& o, const std::string& key, py::handle value) { od::assign(o, key, value, name); },
      py::arg("key"), py::arg("value"),
      "Set any option by its key in options files (a choice by its name), checked against its rule: "
      "InputError (ValueError) naming the key and the rule; the options are unchanged then");
  cls.def("to_dict", &od::to_dict<Options>, "Every option by its key (a choice by its name), as in options files");
  cls.def_static(
      "from_dict", [](const py::dict& d) { return od::from_dict<Options>(d, name); }, py::arg("values"),
      "The defaults with the given keys set (as set() does, each checked)");
  cls.def(
      "__eq__", [](const Options& a, const Options& b) { return od::to_dict(a).equal(od::to_dict(b)); },
      py::is_operator());
  cls.def(py::pickle([](const Options& o) { return od::to_dict(o); },
                     [](const py::dict& d) { return od::from_dict<Options>(d, name); }));
  cls.def("__repr__", [](const Options& o) {
    std::string out = name + "(";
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
