// The simulated cell's regime per difficulty: the online protocol of verifier.h (cosine, k = 11,
// bootstrap 20 / 6 per class, refit every 20) on the default simulated dataset, R seeded
// shuffles (std::mt19937_64 seeds 1..R with std::shuffle, libstdc++), l = 100 and l = 50.
// Prints the Markdown rows of docs/SIMULATOR.md. Not part of the build; from the repo root:
//   c++ -std=c++23 -O2 -Iinclude scripts/sim_regime.cc build/libfv_verifier.a build/libfv_core.a \
//       -lfmt -o /tmp/sim_regime && for d in 0 0.25 0.5 0.75 1; do /tmp/sim_regime $d 30; done
// (`forceverify experiment online` is the supported tool; this program only pins the numbers the
// simulator's defaults were tuned with.)
#include <cstdlib>
#include <numeric>
#include <random>
#include <algorithm>
#include "forceverify/sim.h"
#include "forceverify/verifier.h"
#include "forceverify/signal.h"
using namespace forceverify;
int main(int argc, char** argv) {
  SimOptions o; o.difficulty = std::atof(argv[1]); int runs = std::atoi(argv[2]);
  auto d = SimulateDataset(o);
  std::vector<std::vector<double>> X;
  for (auto& t : d->trials) X.push_back(*ExtractFeatures(t.trace, FeatureParams{}));
  for (const char* rule : {"lvalue:100", "lvalue:50"}) {
    double tp=0,fp=0,tn=0,fn=0,ver=0,early=0,late=0;
    for (int r = 0; r < runs; ++r) {
      std::vector<int> order(X.size()); std::iota(order.begin(), order.end(), 0);
      std::mt19937_64 g(r + 1); std::shuffle(order.begin(), order.end(), g);
      VerifierOptions vo; vo.rule = rule; auto v = Verifier::Create(vo);
      for (size_t i = 0; i < order.size(); ++i) { int id = order[i];
        Outcome out; out.trial_id = id; out.decision = v->DecideFeatures(X[id]); out.truth = *d->trials[id].label;
        if (out.decision.verdict == Verdict::kUncertain) { out.verified = VerifiedLabel{*d->trials[id].label, LabelSource::kSimulator}; out.features = X[id];
          if (i >= 100 && i < 300) ++early; if (i >= 504) ++late; }
        v->Record(out); }
      auto& c = v->counters(); tp+=c.tp; fp+=c.fp; tn+=c.tn; fn+=c.fn; ver+=c.verifications();
    }
    std::printf("| %.2f | %s | %.2f%% | %.2f%% | %.1f | %.1f | %.1f | %.1f | %.1f | %.0f%% | %.0f%% |\n", o.difficulty, rule+7,
      100*tp/(tp+fp), 100*tp/(tp+fn), ver/runs, tp/runs, fp/runs, tn/runs, fn/runs, 100*early/runs/200, 100*late/runs/200);
  }
}
