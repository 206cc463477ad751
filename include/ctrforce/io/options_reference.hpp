// ctrforce — the options reference (docs/options.md), generated from the option tables so
// that the documentation cannot drift from the code (a test compares the two).
#pragma once

#include <string>

#include "ctrforce/core/config.hpp"
#include "ctrforce/cosserat/types.hpp"
#include "ctrforce/estimator/types.hpp"
#include "ctrforce/pcs/types.hpp"
#include "ctrforce/schema/options.hpp"

namespace ctrforce {

CTRFORCE_INLINE std::string options_reference_markdown();
#if !defined(CTRFORCE_COMPILED) || defined(CTRFORCE_DEFINE_OPTIONS_REFERENCE)
CTRFORCE_INLINE std::string options_reference_markdown() {
  std::string md =
      "# Options reference\n\n"
      "Generated from the option tables in the code (`ObserverOptions::fields()`, `PcsOptions::fields()`,\n"
      "`CosseratOptions::fields()`); a test keeps this file equal to them. The same names are the keys of\n"
      "`ctrforce estimate --config` files (observer and PCS keys) and the attributes of the Python\n"
      "options classes. `ctrforce estimate --print-config` prints the observer and PCS keys with their\n"
      "values as TOML.\n\n";
  md += "## Observer (`ObserverOptions`; keys of `ctrforce estimate --config`)\n\n" +
        schema::markdown_table(ObserverOptions::fields());
  md += "\n## PCS model (`PcsOptions`; keys of `ctrforce estimate --config`)\n\n" +
        schema::markdown_table(PcsOptions::fields());
  md += "\n## Cosserat solver (`CosseratOptions`; Python and C++)\n\n" +
        schema::markdown_table(CosseratOptions::fields());
  return md;
}
#endif

}  // namespace ctrforce
