// Analytic descriptor field: encode cost and forward (features + Jacobians) throughput, against cloud size and
// query count, on the test cup.
#include <benchmark/benchmark.h>

#include "../tests/descriptor/test_shapes.hpp"
#include "nodtamp/descriptor/analytic_field.hpp"
#include "nodtamp/descriptor/query_points.hpp"

namespace {

using namespace nodtamp;
using descriptor::AnalyticField;

// Queries in a gripper-sized box (8 x 8 x 8 cm) around the handle of the cup.
descriptor::Points gripper_queries(int count) {
  const test::CupParams cup;
  return descriptor::box_query_points(Eigen::Vector3d::Constant(0.04), count, 1, cup.handle_apex());
}

void BM_AnalyticEncode(benchmark::State& state) {
  const AnalyticField field;
  const auto cloud = test::sample_cup({}, static_cast<int>(state.range(0)), 1, 0.0005);
  for (auto _ : state) benchmark::DoNotOptimize(field.encode(cloud));
}
BENCHMARK(BM_AnalyticEncode)->Arg(500)->Arg(2000)->Arg(5000)->Unit(benchmark::kMillisecond);

void BM_AnalyticForward(benchmark::State& state) {
  const AnalyticField field;
  const auto shape = field.encode(test::sample_cup({}, static_cast<int>(state.range(0)), 1, 0.0005));
  const auto q = gripper_queries(static_cast<int>(state.range(1)));
  descriptor::Features f;
  AnalyticField::Workspace ws;
  for (auto _ : state) {
    field.forward(shape, q, f, ws);
    benchmark::DoNotOptimize(f.data());
  }
  state.SetItemsProcessed(state.iterations() * q.cols());
}
BENCHMARK(BM_AnalyticForward)->ArgsProduct({{500, 2000, 5000}, {100, 500, 2000}})->Unit(benchmark::kMicrosecond);

void BM_AnalyticBackward(benchmark::State& state) {
  const AnalyticField field;
  const auto shape = field.encode(test::sample_cup({}, 2000, 1, 0.0005));
  const auto q = gripper_queries(500);
  descriptor::Features f;
  AnalyticField::Workspace ws;
  field.forward(shape, q, f, ws);
  const descriptor::Features up = descriptor::Features::Ones(f.rows(), f.cols());
  descriptor::Points g;
  for (auto _ : state) {
    field.backward(shape, ws, up, g);
    benchmark::DoNotOptimize(g.data());
  }
  state.SetItemsProcessed(state.iterations() * q.cols());
}
BENCHMARK(BM_AnalyticBackward)->Unit(benchmark::kMicrosecond);

}  // namespace
