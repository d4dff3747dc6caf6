// Reads a server's Prometheus text (/metrics) over plain HTTP, blocking, with a 5 s timeout.
#pragma once

#include <map>
#include <optional>
#include <string>

#include "sim_options.hpp"

namespace embody::sim {

// name (with its {labels}, if any) -> value.
using MetricValues = std::map<std::string, double>;

// GET http://host:port/metrics. nullopt (and `error` set) when the server cannot be reached or
// does not answer 200.
std::optional<MetricValues> scrape_metrics(const WsUrl& server, std::string& error);

// Parses Prometheus text exposition: "name{labels} value" lines; comments and blank lines skipped.
MetricValues parse_metrics(const std::string& text);

// The value of `name`, or `fallback` when absent.
double metric(const MetricValues& m, const std::string& name, double fallback = 0.0);
// The sum of every labelled series of `name` (name{...}).
double metric_sum(const MetricValues& m, const std::string& name);

}  // namespace embody::sim
