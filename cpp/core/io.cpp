// ctrforce — the compiled core: file formats (TOML, CSV) and the option schema, compiled once for the project's own
// targets (include/ctrforce/core/config.hpp).
#define CTRFORCE_DEFINE_IO_CSV_COLUMNS
#define CTRFORCE_DEFINE_IO_ESTIMATES_CSV
#define CTRFORCE_DEFINE_IO_LISTS
#define CTRFORCE_DEFINE_IO_OPTIONS_TOML
#define CTRFORCE_DEFINE_IO_ROBOT_TOML
#define CTRFORCE_DEFINE_IO_SCENARIO_TOML
#define CTRFORCE_DEFINE_IO_SHAPE_CSV
#define CTRFORCE_DEFINE_IO_SIMULATED_LOG
#define CTRFORCE_DEFINE_IO_TOML
#define CTRFORCE_DEFINE_IO_TRACKER_LOG
#define CTRFORCE_DEFINE_IO_TRACKER_TOML
#define CTRFORCE_DEFINE_OPTIONS_REFERENCE
#define CTRFORCE_DEFINE_SCHEMA_OPTIONS

#include "ctrforce/io/csv_columns.hpp"
#include "ctrforce/io/estimates_csv.hpp"
#include "ctrforce/io/lists.hpp"
#include "ctrforce/io/options_reference.hpp"
#include "ctrforce/io/options_toml.hpp"
#include "ctrforce/io/robot_toml.hpp"
#include "ctrforce/io/scenario_toml.hpp"
#include "ctrforce/io/shape_csv.hpp"
#include "ctrforce/io/simulated_log.hpp"
#include "ctrforce/io/toml.hpp"
#include "ctrforce/io/tracker_log.hpp"
#include "ctrforce/io/tracker_toml.hpp"
#include "ctrforce/schema/options.hpp"
