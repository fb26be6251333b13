// furrow — `furrow accuracy`: the reference problems, the grid of settings, the chart and the map
// (accuracy.h says what each problem measures and what is written).
#include "accuracy.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <numbers>
#include <optional>
#include <random>
#include <sstream>

#include "bed_file.h"
#include "build_info.h"
#include "command.h"
#include "furrow/analysis/statistics.h"
#include "furrow/contact_law.h"
#include "furrow/plot/plot.h"
#include "furrow/plot/raster.h"
#include "furrow/world.h"
#include "run_folder.h"
#include "scene_file.h"

namespace furrow {

namespace {

// ---------------------------------------------------------------------------------------------
// Settings and what a run of one costs.

const char* precisionName(Precision precision) {
    return precision == Precision::singlePrecision ? "float" : "double";
}

std::string number(double value) {
    if (std::isinf(value)) return "inf";
    if (std::isnan(value)) return "nan";
    char text[32];
    std::snprintf(text, sizeof text, "%.6g", value);
    return text;
}

/// One point of the grid: the numerical choices a scene makes.
struct Setting {
    Integrator integrator = Integrator::velocityVerlet;
    double dtOverTau = 0.01;
    TangentialModel tangential = TangentialModel::regularizedCoulomb;
    double skin = 0.15;
    Precision precision = Precision::doublePrecision;
    ActivityMode activity = ActivityMode::all;  ///< adaptive: the default thresholds but sleepSpeed (MODEL.md, "Adaptive activity")
    double sleepSpeed = NumericsParams{}.sleepSpeed;  ///< adaptive activity's numerics.sleep_speed (unit: sqrt(g d))

    bool isDefault() const {
        const NumericsParams n;
        const MaterialParams m;
        return integrator == n.integrator && dtOverTau == n.timeStepOverTau && tangential == m.tangentialModel &&
               skin == n.skin && precision == n.precision && activity == n.activity && sleepSpeed == n.sleepSpeed;
    }
    void applyTo(SceneParams& scene) const {
        scene.numerics.integrator = integrator;
        scene.numerics.precision = precision;
        scene.numerics.activity = activity;
        scene.numerics.sleepSpeed = sleepSpeed;
        scene.numerics.timeStepOverTau = dtOverTau;
        scene.numerics.skin = skin;
        scene.material.tangentialModel = tangential;
    }
    std::string label() const {
        std::ostringstream out;
        out << integratorName(integrator) << (precision == Precision::singlePrecision ? " float" : "") << " dt/tau=" << dtOverTau
            << " " << (tangential == TangentialModel::spring ? "spring" : "regularized_coulomb") << " skin=" << skin
            << (activity == ActivityMode::adaptive ? " adaptive sleep_speed=" + number(sleepSpeed) : "");
        return out.str();
    }
};

const char* tangentialName(TangentialModel model) {
    return model == TangentialModel::spring ? "spring" : "regularized_coulomb";
}

const char* activityName(ActivityMode mode) { return mode == ActivityMode::adaptive ? "adaptive" : "all"; }

/// Wall and CPU time and work of the steps taken (the cost columns). The CPU time is the process's: every
/// run here has one thread (the plow scene sets threads = 1), so it is the run's work, and on a loaded
/// machine it does not count the time other programs held the core, which the wall time does. The chart's
/// cost axis and the summary's speed-ups use it.
struct Cost {
    double wallSeconds = 0;
    double cpuSeconds = 0;
    double simulatedTime = 0;
    double particleSteps = 0;
    double secondsPerTimeUnit() const { return simulatedTime > 0 ? wallSeconds / simulatedTime : 0; }
    double cpuSecondsPerTimeUnit() const { return simulatedTime > 0 ? cpuSeconds / simulatedTime : 0; }
    double particleStepsPerSecond() const { return wallSeconds > 0 ? particleSteps / wallSeconds : 0; }
};

/// CPU time the process has used (unit: s).
double processCpuSeconds() {
    timespec t{};
    clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
    return static_cast<double>(t.tv_sec) + 1e-9 * static_cast<double>(t.tv_nsec);
}

/// The machine's 1-minute load average (/proc/loadavg), "unknown" where there is none.
std::string loadAverage() {
    std::ifstream in("/proc/loadavg");
    std::string value;
    return in >> value ? value : "unknown";
}

/// Steps the world n steps, adding the wall and CPU time to cost.
void timedStep(World& world, std::int64_t n, Cost& cost) {
    const auto start = std::chrono::steady_clock::now();
    const double cpuStart = processCpuSeconds();
    world.step(n);
    cost.cpuSeconds += processCpuSeconds() - cpuStart;
    cost.wallSeconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    cost.simulatedTime += static_cast<double>(n) * world.model().timeStep;
    cost.particleSteps += static_cast<double>(n) * world.state().grainCount;
}

/// One row of pareto.csv.
struct Row {
    Setting setting;
    std::string problem, metric;
    double error = 0;  ///< relative error (dimensionless); infinity if the run blew up
    double noise = 0;  ///< the statistical error of the comparison (plow), 0 for deterministic problems
    Cost cost;
    std::string note;  ///< why a run has no error (blew up ...)
};

/// Runs one problem at one setting for its metrics (rows of that setting and problem, which share one run
/// and so its cost) and appends them: a run that throws (the guard fired, a refused setting) gives every
/// metric an infinite error and the message.
void measureRows(const Setting& setting, const std::string& problem, const std::vector<std::string>& metrics,
                 const std::function<void(std::vector<Row>&)>& measure, std::vector<Row>& rows) {
    std::vector<Row> group;
    for (const std::string& metric : metrics) group.push_back(Row{setting, problem, metric, 0, 0, {}, {}});
    try {
        measure(group);
    } catch (const std::exception& error) {
        for (Row& row : group) {
            row.error = INFINITY;
            row.note = error.what();
        }
    }
    for (Row& row : group) row.cost = group.front().cost;
    rows.insert(rows.end(), group.begin(), group.end());
}

// ---------------------------------------------------------------------------------------------
// The problems with exact answers.

/// Relative speed along the line of centres of grains 0 and 1, and their overlap.
struct PairGeometry {
    double overlap = 0, normalSpeed = 0;
};

PairGeometry pairGeometry(const World& world) {
    const State& s = world.state();
    int a = 0, b = 1;
    if (s.grainId[0] != 0) std::swap(a, b);
    const double length = world.model().scene.domain.length;
    double dx = s.x[a] - s.x[b];
    dx -= length * std::nearbyint(dx / length);
    const double dy = s.y[a] - s.y[b], distance = std::hypot(dx, dy);
    return {s.radius[a] + s.radius[b] - distance, ((s.vx[a] - s.vx[b]) * dx + (s.vy[a] - s.vy[b]) * dy) / distance};
}

SceneParams twoDisks(double r1, double r2) {
    SceneParams scene;
    scene.name = "two-disk collision";
    scene.domain.length = 20;
    scene.domain.gravity = 0;
    scene.domain.floor = FloorKind::none;
    scene.plow.enabled = false;
    const double gap = 0.05;
    scene.grains.explicitGrains = {ExplicitGrain{10 - r1 - gap / 2, 5, r1, 1, 0, 0}, ExplicitGrain{10 + r2 + gap / 2, 5, r2, -1, 0, 0}};
    return scene;
}

struct CollisionResult {
    double restitution = 0, contactTime = 0;
};

/// A head-on collision stepped until the disks have separated; crossing times interpolated linearly.
CollisionResult collide(World& world, Cost& cost) {
    PairGeometry before = pairGeometry(world);
    const double approach = -before.normalSpeed;
    double touch = -1, release = -1, time = world.state().time;
    for (int n = 0; n < 200000 && release < 0; ++n) {
        timedStep(world, 1, cost);
        const PairGeometry now = pairGeometry(world);
        const double t = world.state().time;
        if (touch < 0 && before.overlap <= 0 && now.overlap > 0)
            touch = time + (t - time) * (-before.overlap) / (now.overlap - before.overlap);
        if (touch >= 0 && before.overlap > 0 && now.overlap <= 0)
            release = time + (t - time) * before.overlap / (before.overlap - now.overlap);
        before = now;
        time = t;
    }
    if (release < 0) throw std::runtime_error("the disks did not separate");
    timedStep(world, 2, cost);
    return {pairGeometry(world).normalSpeed / approach, release - touch};
}

void collisionProblem(const Setting& setting, std::vector<Row>& rows) {
    const double p = GrainParams{}.polydispersity, rMin = 0.5 * (1 - p), rMax = 0.5 * (1 + p);
    measureRows(setting, "two_disk_collision", {"restitution", "contact_time"}, [&](std::vector<Row>& group) {
        Row &restitution = group[0], &contact = group[1];
        for (const auto& [r1, r2] : {std::pair{rMin, rMin}, std::pair{0.5, 0.5}, std::pair{rMax, rMax}, std::pair{rMin, rMax}}) {
            SceneParams scene = twoDisks(r1, r2);
            setting.applyTo(scene);
            World world(scene);
            world.prepareBed();
            // The engine's masses: listed grains weigh m̄ on average over the listed grains (Model::density).
            const double m1 = diskMass(world.model().density, r1), m2 = diskMass(world.model().density, r2),
                         reduced = r1 * r2 / (r1 + r2);
            const PairCollision exact = analyzeCollision(normalStiffness(scene.material.stiffness, reduced),
                                                         normalDamping(world.model().eta, reduced), m1 * m2 / (m1 + m2));
            const CollisionResult measured = collide(world, restitution.cost);
            restitution.error = std::max(restitution.error, std::fabs(measured.restitution / exact.restitution - 1));
            contact.error = std::max(contact.error, std::fabs(measured.contactTime / exact.contactDuration - 1));
        }
    }, rows);
}

void slidingDiskProblem(const Setting& setting, double scale, std::vector<Row>& rows) {
    SceneParams scene;
    scene.name = "sliding disk";
    scene.domain.length = 40;
    scene.domain.floor = FloorKind::flatWall;
    scene.plow.enabled = false;
    const double v0 = 3.0, r = 0.5;
    scene.grains.explicitGrains = {ExplicitGrain{2, r, r, v0, 0, 0}};
    setting.applyTo(scene);
    measureRows(setting, "sliding_disk", {"final_speed", "frictional_dissipation"}, [&](std::vector<Row>& group) {
        World world(scene);
        world.prepareBed();
        world.resetLedger();
        // Slipping ends after v0 / (3 mu g) = 3.3 time units; run 4 (the scene file's total time).
        const auto steps = static_cast<std::int64_t>(std::ceil(std::max(3.6, 4.0 * scale) / world.model().timeStep));
        timedStep(world, steps, group[0].cost);
        const double m = diskMass(world.model().density, r);  // the engine's mass (m̄: one listed grain)
        group[0].error = std::fabs(world.state().vx[0] / (2.0 / 3.0 * v0) - 1);
        group[1].error = std::fabs(world.state().ledger.frictionalDissipation / (m * v0 * v0 / 6) - 1);
    }, rows);
}

/// The elastic, frictionless gas of the chart's energy-drift problem (120 disks on the flat wall).
SceneParams elasticGasScene() {
    SceneParams scene;
    scene.name = "elastic gas";
    scene.domain.length = 24;
    scene.domain.floor = FloorKind::flatWall;
    scene.plow.enabled = false;
    scene.material.eta = 0.0;
    scene.material.friction = 0.0;
    // 120 disks of five radii across the default size range on a loose lattice, random velocities of
    // speed 2 (fixed seed). Five radii, not 120: the model states a limit for every listed radius pair.
    std::mt19937_64 random(7);
    std::uniform_real_distribution<double> unit(0.0, 1.0);
    const double p = scene.grains.polydispersity;
    for (int row = 0; row < 8; ++row)
        for (int column = 0; column < 15; ++column) {
            const double r = 0.5 * (1 - p) + p * 0.25 * std::floor(5 * unit(random)),
                         angle = 2 * std::numbers::pi * unit(random);
            scene.grains.explicitGrains.push_back(
                ExplicitGrain{0.8 + 1.6 * column, 1.0 + 1.6 * row, r, 2 * std::cos(angle), 2 * std::sin(angle), 0});
        }
    return scene;
}

void elasticGasProblem(const Setting& setting, double scale, std::vector<Row>& rows) {
    SceneParams scene = elasticGasScene();
    setting.applyTo(scene);
    measureRows(setting, "elastic_gas", {"energy_drift"}, [&](std::vector<Row>& group) {
        World world(scene);
        world.prepareBed();
        const double e0 = world.observables().totalEnergy();
        const double kinetic0 = world.observables().translationalKinetic + world.observables().rotationalKinetic;
        const double duration = std::max(0.5, 10.0 * scale);
        const auto steps = static_cast<std::int64_t>(std::ceil(duration / world.model().timeStep));
        double largest = 0;
        for (std::int64_t n = 0; n < steps; n += 10) {
            timedStep(world, 10, group[0].cost);
            largest = std::max(largest, std::fabs(world.observables().totalEnergy() - e0));
        }
        group[0].error = largest / kinetic0;
    }, rows);
}

/// A column of three grains at rest on the flat wall, at x = 499.5 of the paper's 500 d period
/// (frictionless and exactly aligned, so only the normal law holds it): the grain-grain overlaps against
/// their exact static values n m g / k_n (n: the grains above). Each is about 1e-4 d, the difference of
/// two numbers near r_i + r_j = 1 d: where the float pair kernel's rounding shows (docs/MODEL.md, "Precision").
void restingColumnProblem(const Setting& setting, std::vector<Row>& rows) {
    SceneParams scene;
    scene.name = "resting column";
    scene.domain.length = 500;
    scene.domain.floor = FloorKind::flatWall;
    scene.plow.enabled = false;
    scene.material.friction = 0;
    const double x = 499.5, r = 0.5;
    for (int k = 0; k < 3; ++k) scene.grains.explicitGrains.push_back(ExplicitGrain{x, r + 2 * r * k, r, 0, 0, 0});
    setting.applyTo(scene);
    measureRows(setting, "resting_column", {"overlap"}, [&](std::vector<Row>& group) {
        Row& overlap = group[0];
        World world(scene);
        world.prepareBed();
        // Damped to rest (double: speeds below 1e-10, overlaps to 1e-9) in 30 time units, at any --scale:
        // the answer is the state at rest.
        const double duration = 30.0;
        timedStep(world, static_cast<std::int64_t>(std::ceil(duration / world.model().timeStep)), overlap.cost);
        const State& s = world.state();
        double height[3] = {0, 0, 0};
        for (int i = 0; i < 3; ++i) height[s.grainId[static_cast<size_t>(i)]] = s.y[static_cast<size_t>(i)];
        const double mass = diskMass(world.model().density, r), kn = normalStiffness(scene.material.stiffness, r / 2);
        for (int k = 0; k < 2; ++k) {
            const double measured = 2 * r - (height[k + 1] - height[k]);
            const double exact = (2 - k) * mass * scene.domain.gravity / kn;
            overlap.error = std::max(overlap.error, std::fabs(measured / exact - 1));
        }
    }, rows);
}

// ---------------------------------------------------------------------------------------------
// The plow from one saved mound state.

/// The plow scene of the chart: the default scene (full), or a small bed of the same law (quick).
SceneParams plowScene(bool quick, double scale) {
    SceneParams scene = parseScene(defaultSceneText(), "default.toml (built in)").params;
    if (quick || scale < 1) {
        scene.name = "small plow (accuracy --quick)";
        scene.grains.count = std::max(150, static_cast<int>(500 * std::min(1.0, scale)));
        scene.domain.length = 40;
        scene.plow.bladeLength = 5;
        scene.plow.tipDepth = 1.5;
        scene.preparation.settledKineticEnergy = 1e-3;
    }
    scene.plow.loweringSpeed = 1.0;  // reach the depth quickly; the window starts from a built mound
    scene.numerics.threads = 1;
    return scene;
}

/// Means and block errors of drag, lift and plowed mass over a window.
struct PlowWindow {
    BlockAverage drag, lift, mass;
};

PlowWindow plowWindow(World& world, double duration, Cost& cost) {
    const auto steps = static_cast<std::int64_t>(std::ceil(duration / world.model().timeStep));
    const std::int64_t every = std::max<std::int64_t>(1, steps / 400);
    std::vector<double> drag, lift, mass;
    for (std::int64_t n = 0; n < steps; n += every) {
        timedStep(world, every, cost);
        const Observables& o = world.observables();
        drag.push_back(o.dragForce);
        lift.push_back(o.liftForce);
        mass.push_back(o.plowedMassArea);
    }
    return {blockAverage(drag, 10), blockAverage(lift, 10), blockAverage(mass, 10)};
}

struct MoundStart {
    SceneParams scene;
    State state;
    double window = 0;
};

MoundStart prepareMound(bool quick, double scale, const std::filesystem::path& out, ProgressLine& progress) {
    MoundStart start;
    start.scene = plowScene(quick, scale);
    World world(start.scene);
    if (progress.due(true)) progress.show("accuracy: preparing the plow's bed (" + std::to_string(start.scene.grains.count) + " grains)");
    world.prepareBed();
    world.placePlow();
    // Lower the blade, then let the mound build for a while at the default settings.
    const double lowering = (start.scene.plow.startClearance + start.scene.plow.tipDepth) / start.scene.plow.loweringSpeed;
    const double build = (quick ? 6.0 : 15.0) * std::min(1.0, scale * 2);
    const auto steps = static_cast<std::int64_t>(std::ceil((lowering + build) / world.model().timeStep));
    for (std::int64_t n = 0; n < steps; n += 1000) {
        world.step(std::min<std::int64_t>(1000, steps - n));
        if (progress.due()) progress.show("accuracy: building the mound " + std::to_string(100 * n / steps) + "%");
    }
    start.state = world.captureState();
    saveState(start.state, (out / "mound.state").string());
    start.window = (quick ? 3.0 : 10.0) * std::min(1.0, scale * 2);
    return start;
}

void plowProblem(const Setting& setting, const MoundStart& start, const std::map<TangentialModel, PlowWindow>& reference,
                 std::vector<Row>& rows) {
    SceneParams scene = start.scene;
    setting.applyTo(scene);
    measureRows(setting, "plow", {"drag", "lift", "plowed_mass"}, [&](std::vector<Row>& group) {
        World world(scene);
        world.restoreState(start.state);
        const PlowWindow w = plowWindow(world, start.window, group[0].cost);
        const PlowWindow& ref = reference.at(setting.tangential);
        auto compare = [](Row& row, const BlockAverage& value, const BlockAverage& exact) {
            row.error = std::fabs(value.mean / exact.mean - 1);
            row.noise = std::hypot(value.error, exact.error) / std::fabs(exact.mean);
        };
        compare(group[0], w.drag, ref.drag);
        compare(group[1], w.lift, ref.lift);
        compare(group[2], w.mass, ref.mass);
    }, rows);
}

// ---------------------------------------------------------------------------------------------
// Outputs.

void writeText(const std::filesystem::path& path, const std::string& text) {
    const std::filesystem::path partial = path.string() + ".partial";
    {
        std::ofstream out(partial, std::ios::binary | std::ios::trunc);
        if (!out) throw CommandError(exitcode::ioFailure, "cannot write " + partial.string());
        out << text;
        if (!out.flush()) throw CommandError(exitcode::ioFailure, "cannot write " + partial.string());
    }
    std::filesystem::rename(partial, path);
}

std::string paretoCsv(const std::vector<Row>& rows) {
    std::ostringstream out;
    out << "method,precision,dt_over_tau,tangential_model,skin,problem,error_metric,error,noise,"
           "wall_seconds_per_time_unit,particle_steps_per_second,activity,cpu_seconds_per_time_unit,sleep_speed\n";
    for (const Row& r : rows)
        out << integratorName(r.setting.integrator) << "," << precisionName(r.setting.precision) << "," << number(r.setting.dtOverTau) << ","
            << tangentialName(r.setting.tangential) << "," << number(r.setting.skin) << "," << r.problem << "," << r.metric
            << "," << number(r.error) << "," << number(r.noise) << "," << number(r.cost.secondsPerTimeUnit()) << ","
            << number(r.cost.particleStepsPerSecond()) << "," << activityName(r.setting.activity) << ","
            << number(r.cost.cpuSecondsPerTimeUnit()) << ","
            << (r.setting.activity == ActivityMode::adaptive ? number(r.setting.sleepSpeed) : "") << "\n";
    return out.str();
}

/// The rows of one (problem, metric) that finished, cheapest first.
std::vector<const Row*> rowsOf(const std::vector<Row>& rows, const std::string& problem, const std::string& metric) {
    std::vector<const Row*> out;
    for (const Row& r : rows)
        if (r.problem == problem && r.metric == metric) out.push_back(&r);
    std::stable_sort(out.begin(), out.end(),
                     [](const Row* a, const Row* b) { return a->cost.cpuSecondsPerTimeUnit() < b->cost.cpuSecondsPerTimeUnit(); });
    return out;
}

/// The Pareto front: going up in cost, each setting more accurate than every cheaper one.
std::vector<const Row*> paretoFront(const std::vector<const Row*>& byCost) {
    std::vector<const Row*> front;
    double best = INFINITY;
    for (const Row* r : byCost)
        if (std::isfinite(r->error) && r->error < best) {
            front.push_back(r);
            best = r->error;
        }
    return front;
}

/// Smallest error a log axis shows (an exact zero is drawn there).
constexpr double kErrorFloor = 1e-12;

void writeParetoPng(const std::filesystem::path& path, const std::vector<Row>& rows, const std::string& problem,
                    const std::string& metric) {
    const auto byCost = rowsOf(rows, problem, metric);
    plot::Figure figure;
    figure.title = problem + ": " + metric + " error against cost";
    figure.xLabel = "CPU seconds per unit of simulated time (log)";
    figure.yLabel = metric + " relative error (log)";
    figure.logX = figure.logY = true;
    // Series hold pointers: keep every series' data alive until the figure is rendered.
    std::map<std::string, std::pair<std::vector<double>, std::vector<double>>> bySeries;
    std::vector<double> defaultX, defaultY, frontX, frontY, noiseX, noiseY;
    for (const Row* r : byCost) {
        if (!std::isfinite(r->error) || !(r->cost.cpuSecondsPerTimeUnit() > 0)) continue;
        const double x = std::log10(r->cost.cpuSecondsPerTimeUnit()), y = std::log10(std::max(r->error, kErrorFloor));
        auto& series = bySeries[std::string(integratorName(r->setting.integrator)) + " " + precisionName(r->setting.precision) +
                                (r->setting.activity == ActivityMode::adaptive ? " adaptive" : "")];
        series.first.push_back(x);
        series.second.push_back(y);
        if (r->setting.isDefault()) {
            defaultX.push_back(x);
            defaultY.push_back(y);
        }
        if (r->noise > 0) {
            noiseX.push_back(x);
            noiseY.push_back(std::log10(std::max(r->noise, kErrorFloor)));
        }
    }
    for (const Row* r : paretoFront(byCost)) {
        frontX.push_back(std::log10(r->cost.cpuSecondsPerTimeUnit()));
        frontY.push_back(std::log10(std::max(r->error, kErrorFloor)));
    }
    std::size_t k = 0;
    for (auto& [name, data] : bySeries) {
        plot::Series s{name, data.first.data(), data.second.data(), data.first.size(), plot::palette(k++),
                       plot::Series::Style::points, 4.f};
        s.marker = static_cast<plot::Series::Marker>(k % 4);
        figure.series.push_back(s);
    }
    if (!frontX.empty())
        figure.series.push_back({"Pareto front", frontX.data(), frontY.data(), frontX.size(), plot::rgba(40, 40, 40),
                                 plot::Series::Style::line, 1.5f});
    if (!noiseX.empty()) {
        plot::Series s{"statistical noise of the comparison", noiseX.data(), noiseY.data(), noiseX.size(),
                       plot::rgba(150, 150, 150), plot::Series::Style::points, 2.f};
        s.marker = plot::Series::Marker::circle;
        figure.series.push_back(s);
    }
    if (!defaultX.empty()) {
        plot::Series s{"default (velocity_verlet, dt = tau/100)", defaultX.data(), defaultY.data(), defaultX.size(),
                       plot::rgba(220, 30, 30), plot::Series::Style::points, 8.f};
        s.marker = plot::Series::Marker::circle;
        figure.series.push_back(s);
    }
    if (figure.series.empty()) return;  // every run blew up
    plot::writePng(path.string(), plot::render(figure, 1280, 860));
}

std::string percent(double fraction) {
    char text[32];
    std::snprintf(text, sizeof text, "%.3g %%", 100 * fraction);
    return text;
}

std::string summaryText(const std::vector<Row>& rows, const std::vector<std::pair<std::string, std::string>>& metrics,
                        const std::string& preface) {
    std::ostringstream out;
    out << preface;
    for (const auto& [problem, metric] : metrics) {
        const auto byCost = rowsOf(rows, problem, metric);
        const Row* base = nullptr;
        for (const Row* r : byCost)
            if (r->setting.isDefault()) base = r;
        out << "\n" << problem << " / " << metric << ":\n";
        if (base)
            out << "  default (" << base->setting.label() << "): error " << percent(base->error)
                << (base->noise > 0 ? " (noise " + percent(base->noise) + (base->error < 2 * base->noise ? ", within noise)" : ")") : "")
                << ", " << number(base->cost.cpuSecondsPerTimeUnit()) << " CPU s per time unit\n";
        // The default with the float kernel and/or adaptive activity, the cheap variants a scene can switch on.
        if (base)
            for (const Row* r : byCost) {
                Setting plain = r->setting;
                plain.precision = Precision::doublePrecision;
                plain.activity = ActivityMode::all;
                if (r == base || !plain.isDefault() || r->setting.sleepSpeed != NumericsParams{}.sleepSpeed) continue;
                out << "  default with" << (r->setting.precision == Precision::singlePrecision ? " float" : "")
                    << (r->setting.precision == Precision::singlePrecision && r->setting.activity == ActivityMode::adaptive ? " and" : "")
                    << (r->setting.activity == ActivityMode::adaptive ? " adaptive activity" : "") << ": error " << percent(r->error);
                if (r->noise > 0 && r->error < 2 * r->noise) out << " (within noise " << percent(r->noise) << ")";
                if (r->cost.cpuSecondsPerTimeUnit() > 0)
                    out << ", " << number(base->cost.cpuSecondsPerTimeUnit() / r->cost.cpuSecondsPerTimeUnit()) << "x the default's speed";
                out << "\n";
            }
        for (double tolerance : {0.01, 0.05}) {
            const Row* cheapest = nullptr;
            for (const Row* r : byCost)
                if (r->error <= tolerance) {
                    cheapest = r;
                    break;
                }
            out << "  cheapest within " << percent(tolerance) << ": ";
            if (!cheapest) {
                out << "none of the settings\n";
                continue;
            }
            out << cheapest->setting.label() << ", error " << percent(cheapest->error);
            if (cheapest->noise > 0 && cheapest->error < 2 * cheapest->noise) out << " (within noise " << percent(cheapest->noise) << ")";
            if (base && cheapest->cost.cpuSecondsPerTimeUnit() > 0)
                out << ", " << number(base->cost.cpuSecondsPerTimeUnit() / cheapest->cost.cpuSecondsPerTimeUnit())
                    << "x the default's speed";
            out << "\n";
        }
        int failed = 0;
        for (const Row* r : byCost) failed += !std::isfinite(r->error);
        if (failed > 0) {
            out << "  blew up or failed: " << failed << " setting(s):";
            for (const Row* r : byCost)
                if (!std::isfinite(r->error)) out << " [" << r->setting.label() << "]";
            out << "\n";
        }
    }
    return out.str();
}

// ---------------------------------------------------------------------------------------------
// The grid.

/// The settings of a problem: the collision-type problems take the integrators, steps and the float kernel;
/// the plow (`plow`) also the tangential models, the skins (full chart) and adaptive activity.
std::vector<Setting> settingsGrid(bool quick, bool plow) {
    const bool withTangential = plow, withSkin = plow;
    const std::vector<double> dts = quick ? std::vector<double>{0.005, 0.01, 0.02, 0.04}
                                          : std::vector<double>{0.0025, 0.005, 0.01, 0.02, 0.04, 0.08};
    std::vector<TangentialModel> models = {TangentialModel::regularizedCoulomb};
    if (withTangential) models.push_back(TangentialModel::spring);
    std::vector<double> skins = {0.15};
    if (withSkin && !quick) skins = {0.05, 0.15, 0.4};
    std::vector<Setting> grid;
    for (Integrator integrator : {Integrator::velocityVerlet, Integrator::symplecticEuler, Integrator::gear})
        for (double dt : dts)
            for (TangentialModel model : models)
                for (double skin : skins) {
                    if (integrator == Integrator::gear && model == TangentialModel::spring) continue;  // refused (no Gear path)
                    // Other skins only for the default method and step (a skin changes the cost, not the answer).
                    if (skin != 0.15 && !(integrator == Integrator::velocityVerlet && dt == 0.01)) continue;
                    grid.push_back({integrator, dt, model, skin});
                }
    // The float pair kernel with the default method and every tangential model: at every step in the
    // full chart, at the default step in the quick one.
    for (double dt : dts)
        for (TangentialModel model : models)
            if (!quick || dt == NumericsParams{}.timeStepOverTau)
                grid.push_back({Integrator::velocityVerlet, dt, model, 0.15, Precision::singlePrecision});
    // Adaptive activity (issue 11) on the plow, where grains come to rest: velocity Verlet with regularized
    // Coulomb friction in either precision, every step but the finest (the dearest) in the full chart, the
    // default step in the quick one; at the default step also half and twice the default sleep speed. The
    // other problems keep every grain moving or are too short for a grain to fall asleep.
    if (plow) {
        const double sleepSpeed = NumericsParams{}.sleepSpeed;
        for (Precision precision : {Precision::doublePrecision, Precision::singlePrecision})
            for (double dt : dts)
                if (quick ? dt == NumericsParams{}.timeStepOverTau : dt > dts.front())
                    grid.push_back({Integrator::velocityVerlet, dt, TangentialModel::regularizedCoulomb, 0.15, precision,
                                    ActivityMode::adaptive, sleepSpeed});
        for (double speed : {0.5 * sleepSpeed, 2 * sleepSpeed})
            grid.push_back({Integrator::velocityVerlet, NumericsParams{}.timeStepOverTau, TangentialModel::regularizedCoulomb, 0.15,
                            Precision::doublePrecision, ActivityMode::adaptive, speed});
    }
    return grid;
}

// ---------------------------------------------------------------------------------------------
// The stability map.

/// An integrator and the pair kernel's precision: what the stability map bisects over.
struct StabilityMethod {
    Integrator integrator = Integrator::velocityVerlet;
    Precision precision = Precision::doublePrecision;
    /// The scene at dt/tau = ratio with this method.
    void applyTo(SceneParams& scene, double ratio) const {
        scene.numerics.integrator = integrator;
        scene.numerics.precision = precision;
        scene.numerics.timeStepOverTau = ratio;
    }
    std::string name() const { return std::string(integratorName(integrator)) + " " + precisionName(precision); }
};

struct StabilityRow {
    StabilityMethod method;
    std::string caseName;
    double measured = 0;
    double analytic = -1;  ///< analytic < 0: no closed form
};

/// Listed grains weigh m̄ on average over the list (grainDensity), so a lone r = 0.4 grain would weigh
/// m̄, not the 0.63 m̄ the smallest grain of a bed weighs. A ballast grain at rest, far from the others
/// (and on the wall at its resting overlap when there is gravity and a wall), gives the listed grains the
/// bed's masses, materialDensity(p) pi r^2: its radius solves (N + 1) / (pi (sum r^2 + r_b^2)) = that
/// density. It is softer than the grains under test, so it never sets a limit.
void giveBedMasses(SceneParams& scene, double x) {
    const double p = scene.grains.polydispersity;
    double sumSquares = 0;
    for (const auto& g : scene.grains.explicitGrains) sumSquares += g.radius * g.radius;
    const double n = static_cast<double>(scene.grains.explicitGrains.size());
    const double ballast = std::sqrt((n + 1) / (std::numbers::pi * materialDensity(p)) - sumSquares);
    double y = scene.domain.floor == FloorKind::flatWall ? ballast : 5;
    if (scene.domain.floor == FloorKind::flatWall && scene.domain.gravity > 0)
        y -= grainMass(ballast, p) * scene.domain.gravity / normalStiffness(scene.material.stiffness, ballast);
    else if (scene.domain.floor == FloorKind::flatWall) y += 1;
    scene.grains.explicitGrains.push_back(ExplicitGrain{x, y, ballast, 0, 0, 0});
}

/// Bisection of the first dt/tau at which blowsUp is true: scan up by factors of 1.25 from `from`, then
/// bisect `iterations` times. Returns the largest dt/tau found stable.
double criticalRatio(const std::function<bool(double)>& blowsUp, double from, int iterations) {
    double low = from, high = -1;
    if (blowsUp(low)) return 0;
    for (double r = from * 1.25; r < 4; r *= 1.25) {
        if (blowsUp(r)) {
            high = r;
            break;
        }
        low = r;
    }
    if (high < 0) return low;
    for (int i = 0; i < iterations; ++i) {
        const double mid = 0.5 * (low + high);
        (blowsUp(mid) ? high : low) = mid;
    }
    return low;
}

/// Blow-up of a collision scene: the guard fires, or the energy after the contact exceeds the energy
/// before by more than 1 % (no work is injected).
bool collisionBlowsUp(const SceneParams& base, const StabilityMethod& method, double dtOverTau) {
    SceneParams scene = base;
    method.applyTo(scene, dtOverTau);
    try {
        World world(scene);
        world.prepareBed();
        const double before = world.observables().totalEnergy();
        // Long enough for the approach (0.05 d at relative speed 2) and any contact, at any dt.
        const auto steps = static_cast<std::int64_t>(std::ceil(0.2 / world.model().timeStep)) + 20;
        world.step(steps);
        return !(world.observables().totalEnergy() <= 1.01 * before);
    } catch (const BlowUpError&) {
        return true;
    }
}

/// Blow-up of a resting contact (a grain on the flat wall, pressed by gravity, let go slightly off its
/// rest): the largest oscillation energy of the last 1000 of 4000 steps is more than twice that of the
/// first 1000 (a stable step near its limit swings the measured energy by a constant factor: growth,
/// not the swing, is the test), or any step's is 10^4 times the initial one (thrown off the wall).
struct RestingContact {
    SceneParams scene;
    double mass = 0, stiffness = 0, rest = 0;  ///< the grain's m, k_n and resting overlap m g / k_n
    /// The oscillation's energy about the rest, ½ k_n x² + ½ m v_y² (x: overlap beyond the rest).
    double energy(const State& s) const {
        const double x = (scene.grains.explicitGrains[0].radius - s.y[0]) - rest;
        return 0.5 * stiffness * x * x + 0.5 * mass * s.vy[0] * s.vy[0];
    }
};

/// A grain of radius r pressed on the flat wall by gravity and let go at 1.5 times its resting overlap
/// (it swings by half of it and never leaves the wall), given a bed's mass (giveBedMasses). The grain is
/// body 0 in every sort of the list: it is lower and to the left of the ballast.
RestingContact restingContact(double radius, const StabilityMethod& method, double dtOverTau) {
    RestingContact c;
    SceneParams& scene = c.scene;
    scene.domain.length = 10;
    scene.domain.floor = FloorKind::flatWall;
    scene.plow.enabled = false;
    scene.material.friction = 0;
    scene.numerics.maxOverlapFraction = 1.0;
    method.applyTo(scene, dtOverTau);
    // Let go at 1.5 times its resting overlap: it swings by half of it and never leaves the wall.
    c.mass = grainMass(radius, scene.grains.polydispersity);
    c.stiffness = normalStiffness(scene.material.stiffness, radius);
    c.rest = c.mass * scene.domain.gravity / c.stiffness;
    scene.grains.explicitGrains = {ExplicitGrain{5, radius - 1.5 * c.rest, radius, 0, 0, 0}};
    giveBedMasses(scene, 8.5);
    return c;
}

bool restingBlowsUp(double radius, const StabilityMethod& method, double dtOverTau) {
    const RestingContact contact = restingContact(radius, method, dtOverTau);
    try {
        World world(contact.scene);
        world.prepareBed();
        auto energy = [&] { return contact.energy(world.state()); };
        double first = 0, last = 0;
        const double initial = energy();
        for (int n = 0; n < 4000; ++n) {
            world.step(1);
            const double e = energy();
            // Past the limit the grain is thrown off the wall within the first thousand steps, and then
            // bounces with a bounded energy: a swing 10^4 times the initial energy is growth too.
            if (!std::isfinite(e) || e > 1e4 * initial) return true;
            if (n < 1000) first = std::max(first, e);
            if (n >= 3000) last = std::max(last, e);
        }
        return !(last <= 2 * first);
    } catch (const BlowUpError&) {
        return true;
    }
}

/// Blow-up of a grain of radius r dropped at speed 1 onto the upper end of a still, vertical blade, along
/// its axis: it touches the end disk only (the next one is a spacing, d/20, further down, more than the
/// overlap reaches at this speed), so the pair is contactKinds' grain-plow kind (reduced radius
/// r a / (r + a), the grain's mass against a rigid blade) and has the pair's analytic limit. Blow-up: the
/// guard fires, or the grain leaves with more than 1 % above the kinetic energy it came with (e^2 > 1.01).
bool bladeCollisionBlowsUp(double radius, const StabilityMethod& method, double dtOverTau) {
    SceneParams scene;
    scene.name = "grain on the blade's end";
    scene.domain.length = 20;
    scene.domain.gravity = 0;
    scene.domain.floor = FloorKind::none;
    scene.material.friction = 0;
    scene.numerics.maxOverlapFraction = 1.0;
    method.applyTo(scene, dtOverTau);
    scene.plow.angleOfAttack = 90;
    scene.plow.bladeLength = 2;
    scene.plow.speed = 0;
    scene.plow.tipDepth = -5;  // above the "surface": the blade holds still where it is placed
    scene.plow.startX = 2;
    scene.grains.explicitGrains = {ExplicitGrain{10, 5, radius, 0, 0, 0}};
    giveBedMasses(scene, 16);
    try {
        World world(scene);
        world.prepareBed();
        world.placePlow();
        State state = world.captureState();
        // The grain just above the blade's upper end disk, falling onto it; a fresh neighbour list.
        int top = state.firstPlowDisk();
        for (int k = state.firstPlowDisk(); k < state.bodyCount(); ++k)
            if (state.y[k] > state.y[top]) top = k;
        const double gap = 0.05;
        int grain = 0;  // the listed grain under test (the list may have been sorted)
        while (state.grainId[grain] != 0) ++grain;
        state.x[grain] = state.x[top];
        state.y[grain] = state.y[top] + state.radius[top] + radius + gap;
        state.vx[grain] = 0;
        state.vy[grain] = -1;
        state.listReferenceX.clear();
        state.listReferenceY.clear();
        world.restoreState(state);
        const auto steps = static_cast<std::int64_t>(std::ceil(0.2 / world.model().timeStep)) + 20;
        world.step(steps);
        const State& after = world.state();
        int leaving = 0;
        while (after.grainId[leaving] != 0) ++leaving;
        const double speed2 = after.vx[leaving] * after.vx[leaving] + after.vy[leaving] * after.vy[leaving];
        return !(speed2 <= 1.01);
    } catch (const BlowUpError&) {
        return true;
    }
}

std::vector<StabilityRow> stabilityMap(bool quick, double scale, const MoundStart* mound, ProgressLine& progress) {
    const double p = GrainParams{}.polydispersity, rMin = 0.5 * (1 - p);
    const MaterialParams material;
    const double eta = resolvedEta(material), tau = collisionTime(material.stiffness), mMin = grainMass(rMin, p);
    const int iterations = quick ? 5 : 8;
    std::vector<StabilityRow> rows;
    auto analyticOf = [&](Integrator integrator, double reducedRadius, double mEff) {
        const double kn = normalStiffness(material.stiffness, reducedRadius), cn = normalDamping(eta, reducedRadius);
        return linearStableTimeStep(integrator, kn, cn, mEff) / tau;
    };
    // Each integrator with each precision of the pair kernel. The linear limits do not depend on the
    // precision (k_n dt^2 / m sets them, not the last bits of the overlap); the float rows measure whether
    // the float kernel's rounding moves where a run blows up. The wall's law is double in either precision.
    for (Integrator integrator : {Integrator::velocityVerlet, Integrator::symplecticEuler, Integrator::gear})
        for (Precision precision : {Precision::doublePrecision, Precision::singlePrecision}) {
            const StabilityMethod method{integrator, precision};
            if (progress.due(true)) progress.show("accuracy --stability: " + method.name());
            // Smallest grain pair, head on, frictionless.
            SceneParams pair = twoDisks(rMin, rMin);
            pair.material.friction = 0;
            pair.numerics.maxOverlapFraction = 1.0;
            SceneParams wall = pair;
            giveBedMasses(pair, 16);
            rows.push_back({method, "grain-grain collision (smallest pair)",
                            criticalRatio([&](double r) { return collisionBlowsUp(pair, method, r); }, 0.02, iterations),
                            analyticOf(integrator, rMin / 2, mMin / 2)});
            // The smallest grain into the flat wall.
            wall.domain.floor = FloorKind::flatWall;
            wall.grains.explicitGrains = {ExplicitGrain{5, rMin + 0.05, rMin, 0, -1, 0}};
            giveBedMasses(wall, 12);
            rows.push_back({method, "grain-wall collision (smallest grain)",
                            criticalRatio([&](double r) { return collisionBlowsUp(wall, method, r); }, 0.02, iterations),
                            analyticOf(integrator, rMin, mMin)});
            rows.push_back({method, "grain-wall resting contact (smallest grain)",
                            criticalRatio([&](double r) { return restingBlowsUp(rMin, method, r); }, 0.02, iterations),
                            analyticOf(integrator, rMin, mMin)});
            const double bladeDisk = PlowParams{}.diskDiameter / 2;
            rows.push_back({method, "grain-blade collision (smallest grain, end disk)",
                            criticalRatio([&](double r) { return bladeCollisionBlowsUp(rMin, method, r); }, 0.02, iterations),
                            analyticOf(integrator, rMin * bladeDisk / (rMin + bladeDisk), mMin)});
            if (!mound) continue;
            for (double speed : {2.0, 4.0, 8.0, 16.0}) {
                if (progress.due()) progress.show("accuracy --stability: " + method.name() + " plow v = " + number(speed));
                auto blowsUp = [&](double ratio) {
                    SceneParams scene = mound->scene;
                    method.applyTo(scene, ratio);
                    try {
                        World world(scene);
                        world.restoreState(mound->state);
                        world.setPlowSpeed(speed);
                        world.resetLedger();
                        const auto steps = static_cast<std::int64_t>(std::ceil(std::max(0.2, 1.0 * scale) / world.model().timeStep));
                        world.step(steps);
                        // No guard: the ledger stays closed within 5 % of the work done (and 1 m g d).
                        const double work = std::fabs(world.state().ledger.injectedWork);
                        return !(std::fabs(world.observables().energyResidual) < 0.05 * work + 1.0);
                    } catch (const BlowUpError&) {
                        return true;
                    }
                };
                SceneParams scene = mound->scene;
                method.applyTo(scene, scene.numerics.timeStepOverTau);
                const Model model = World(scene).model();
                rows.push_back({method, "plow v = " + number(speed), criticalRatio(blowsUp, 0.005, iterations),
                                model.stability.stableTimeStep / model.tau});
            }
        }
    return rows;
}

void writeStabilityPng(const std::filesystem::path& path, const std::vector<StabilityRow>& rows) {
    plot::Figure figure;
    figure.title = "critical dt/tau of each integrator and precision";
    figure.xLabel = "case (see the notes)";
    figure.yLabel = "critical dt/tau (log)";
    figure.logY = true;
    std::vector<std::string> cases;
    for (const auto& r : rows)
        if (std::find(cases.begin(), cases.end(), r.caseName) == cases.end()) cases.push_back(r.caseName);
    for (size_t c = 0; c < cases.size(); ++c) figure.notes.push_back(std::to_string(c + 1) + ": " + cases[c]);
    // Per case: the integrators side by side, each with its double (square) and float (triangle) point and
    // its linear limit (diamond, one per integrator: it does not depend on the precision).
    std::map<std::pair<int, int>, std::pair<std::vector<double>, std::vector<double>>> measured;
    std::map<int, std::pair<std::vector<double>, std::vector<double>>> analytic;
    for (const auto& r : rows) {
        const int integrator = static_cast<int>(r.method.integrator), precision = static_cast<int>(r.method.precision);
        const double x = 1 + static_cast<double>(std::find(cases.begin(), cases.end(), r.caseName) - cases.begin()) +
                         0.14 * (integrator - 1);
        if (r.measured > 0) {
            auto& series = measured[{integrator, precision}];
            series.first.push_back(x + 0.035 * (2 * precision - 1));
            series.second.push_back(std::log10(r.measured));
        }
        if (r.analytic > 0 && r.method.precision == Precision::doublePrecision) {
            analytic[integrator].first.push_back(x);
            analytic[integrator].second.push_back(std::log10(r.analytic));
        }
    }
    for (auto& [key, data] : measured) {
        const StabilityMethod method{static_cast<Integrator>(key.first), static_cast<Precision>(key.second)};
        plot::Series s{method.name() + " measured", data.first.data(), data.second.data(), data.first.size(),
                       plot::palette(static_cast<size_t>(key.first)), plot::Series::Style::points, 5.f};
        s.marker = method.precision == Precision::singlePrecision ? plot::Series::Marker::triangle : plot::Series::Marker::square;
        figure.series.push_back(s);
    }
    for (auto& [k, data] : analytic) {
        plot::Series s{std::string(integratorName(static_cast<Integrator>(k))) + " linear limit", data.first.data(),
                       data.second.data(), data.first.size(), plot::palette(static_cast<size_t>(k)), plot::Series::Style::points, 3.f};
        s.marker = plot::Series::Marker::diamond;
        figure.series.push_back(s);
    }
    if (figure.series.empty()) return;
    plot::writePng(path.string(), plot::render(figure, 1280, 860));
}

// ---------------------------------------------------------------------------------------------
// Failure modes (issue 10, "Stability where methods fail"): a figure each, from runs of this invocation.

/// Writes NAME.png and NAME.csv (the figure's data) in out.
void writeFigure(const std::filesystem::path& out, const std::string& name, const plot::Figure& figure) {
    plot::writePng((out / (name + ".png")).string(), plot::render(figure, 1280, 860));
    writeText(out / (name + ".csv"), plot::figureCsv(figure));
}

/// Velocity Verlet past its limit: the resting contact of the map (smallest grain on the wall) just below
/// and just above the analytic omega_0 dt = 2 (sqrt(1 + zeta^2) - zeta); its oscillation energy over the
/// start, until the guard stops the one above.
void verletLimitFigure(const std::filesystem::path& out, double rMin, std::string& notes) {
    const MaterialParams material;
    const double tau = collisionTime(material.stiffness);
    const RestingContact probe = restingContact(rMin, StabilityMethod{}, 0.01);
    const double limit = analyzeCollision(probe.stiffness, normalDamping(resolvedEta(material), rMin), probe.mass)
                             .stableTimeStep / tau;
    std::vector<std::vector<double>> times(2), energies(2);
    const double factors[2] = {0.95, 1.05};
    for (int k = 0; k < 2; ++k) {
        const RestingContact contact = restingContact(rMin, StabilityMethod{}, factors[k] * limit);
        World world(contact.scene);
        world.prepareBed();
        const double initial = contact.energy(world.state());
        try {
            for (int n = 0; n < 400; ++n) {
                world.step(1);
                times[k].push_back(world.state().time / tau);
                energies[k].push_back(std::log10(std::max(1e-300, contact.energy(world.state()) / initial)));
            }
        } catch (const BlowUpError&) {
        }
        notes += "velocity Verlet at " + number(factors[k]) + " of its limit (dt/tau " + number(factors[k] * limit) +
                 "): oscillation energy x" + number(std::pow(10.0, energies[k].empty() ? 0.0 : energies[k].back())) +
                 " after " + std::to_string(energies[k].size()) + " steps" +
                 (energies[k].size() < 400 ? " (then the guard stopped it)" : "") + "\n";
    }
    plot::Figure figure;
    figure.title = "velocity Verlet past its limit: a resting contact (smallest grain on the wall)";
    figure.xLabel = "t / tau";
    figure.yLabel = "oscillation energy / initial (log)";
    figure.logY = true;
    for (int k = 0; k < 2; ++k)
        figure.series.push_back({"dt/tau = " + number(factors[k]) + " x limit " + number(limit), times[k].data(),
                                 energies[k].data(), times[k].size(), plot::palette(static_cast<size_t>(k))});
    writeFigure(out, "failure_verlet_limit", figure);
}

/// Symplectic Euler's energy error: the chart's elastic gas at dt = tau/100 with velocity Verlet and with
/// symplectic Euler, |E - E_0| over the initial kinetic energy against time.
void symplecticEulerFigure(const std::filesystem::path& out, double scale, std::string& notes) {
    const Integrator methods[2] = {Integrator::velocityVerlet, Integrator::symplecticEuler};
    std::vector<std::vector<double>> times(2), errors(2);
    for (int k = 0; k < 2; ++k) {
        SceneParams scene = elasticGasScene();
        scene.numerics.integrator = methods[k];
        World world(scene);
        world.prepareBed();
        const double e0 = world.observables().totalEnergy();
        const double kinetic0 = world.observables().translationalKinetic + world.observables().rotationalKinetic;
        const auto steps = static_cast<std::int64_t>(std::ceil(std::max(0.5, 5.0 * scale) / world.model().timeStep));
        double largest = 0;
        for (std::int64_t n = 0; n < steps; n += 10) {
            world.step(10);
            const double error = std::fabs(world.observables().totalEnergy() - e0) / kinetic0;
            largest = std::max(largest, error);
            times[k].push_back(world.state().time);
            errors[k].push_back(std::log10(std::max(error, 1e-16)));
        }
        notes += std::string(integratorName(methods[k])) + " elastic gas at dt/tau 0.01: largest |E - E0| / K0 " +
                 number(largest) + " over t = " + number(times[k].empty() ? 0.0 : times[k].back()) + "\n";
    }
    plot::Figure figure;
    figure.title = "energy error of an elastic gas at dt = tau/100 (120 disks on the wall)";
    figure.xLabel = "t [sqrt(d/g)]";
    figure.yLabel = "|E - E0| / K0 (log)";
    figure.logY = true;
    for (int k = 0; k < 2; ++k)
        figure.series.push_back({integratorName(methods[k]), times[k].data(), errors[k].data(), times[k].size(),
                                 plot::palette(static_cast<size_t>(k))});
    writeFigure(out, "failure_symplectic_euler", figure);
}

/// Regularized Coulomb friction's creep against the tangential spring: the three-disk pyramid of
/// assets/scenes/pyramid.toml and pyramid_spring.toml (mu = 0.3, gamma_t = 10), the top disk's height.
void creepFigure(const std::filesystem::path& out, std::string& notes) {
    const TangentialModel models[2] = {TangentialModel::regularizedCoulomb, TangentialModel::spring};
    std::vector<std::vector<double>> times(2), heights(2);
    for (int k = 0; k < 2; ++k) {
        const SceneParams scene = pyramidScene(models[k]);
        World world(scene);
        world.prepareBed();
        const auto every = static_cast<std::int64_t>(std::ceil(0.1 / world.model().timeStep));
        for (double t = 0; t < 20.0; t += 0.1) {
            world.step(every);
            const State& st = world.state();
            times[k].push_back(st.time);
            heights[k].push_back(std::max({st.y[0], st.y[1], st.y[2]}));
        }
        notes += std::string(k == 0 ? "regularized Coulomb" : "spring") + " pyramid: top disk at y = " +
                 number(heights[k].back()) + " d after t = " + number(times[k].back()) + " (built at " +
                 number(scene.grains.explicitGrains[2].y) + ")\n";
    }
    plot::Figure figure;
    figure.title = "three-disk pyramid on the wall (mu = 0.3): creep without static friction";
    figure.xLabel = "t [sqrt(d/g)]";
    figure.yLabel = "top disk height [d]";
    figure.includeZeroY = true;
    figure.series.push_back({"regularized Coulomb (pyramid.toml)", times[0].data(), heights[0].data(), times[0].size(), plot::palette(0)});
    figure.series.push_back({"tangential spring (pyramid_spring.toml)", times[1].data(), heights[1].data(), times[1].size(), plot::palette(1)});
    writeFigure(out, "failure_creep", figure);
}

/// The plow's critical dt/tau against its speed (the map's plow rows), with dt = tau/100: where the
/// default stops being enough. Nothing without plow rows.
void plowSpeedFigure(const std::filesystem::path& out, const std::vector<StabilityRow>& rows, std::string& notes) {
    std::map<std::pair<int, int>, std::pair<std::vector<double>, std::vector<double>>> series;  // (integrator, precision)
    for (const auto& r : rows) {
        if (r.caseName.rfind("plow v = ", 0) != 0 || !(r.measured > 0)) continue;
        const double speed = std::stod(r.caseName.substr(9));
        auto& data = series[{static_cast<int>(r.method.integrator), static_cast<int>(r.method.precision)}];
        data.first.push_back(std::log10(speed));
        data.second.push_back(std::log10(r.measured));
    }
    if (series.empty()) return;
    plot::Figure figure;
    figure.title = "plow: critical dt/tau against the plow's speed";
    figure.xLabel = "plow speed v [sqrt(g d)] (log)";
    figure.yLabel = "critical dt/tau (log)";
    figure.logX = figure.logY = true;
    double low = 1e30, high = -1e30;
    for (auto& [key, data] : series) {
        const StabilityMethod method{static_cast<Integrator>(key.first), static_cast<Precision>(key.second)};
        plot::Series s{method.name(), data.first.data(), data.second.data(), data.first.size(),
                       plot::palette(static_cast<size_t>(key.first)), plot::Series::Style::points, 5.f};
        s.marker = method.precision == Precision::singlePrecision ? plot::Series::Marker::triangle : plot::Series::Marker::square;
        figure.series.push_back(s);
        low = std::min(low, data.first.front());
        high = std::max(high, data.first.back());
        // The speed at which the critical step falls to tau/100 (log-linear between the speeds measured).
        std::string where = "above every speed run";
        for (size_t i = 0; i + 1 < data.first.size(); ++i) {
            const double a = data.second[i] + 2, b = data.second[i + 1] + 2;  // log10(critical / 0.01)
            if (a > 0 && b <= 0) {
                where = "at v = " + number(std::pow(10.0, data.first[i] + (data.first[i + 1] - data.first[i]) * a / (a - b)));
                break;
            }
        }
        if (!data.second.empty() && data.second.front() <= -2) where = "below every speed run";
        notes += method.name() + ": dt = tau/100 stops being enough " + where + "\n";
    }
    plot::Line defaultStep;
    defaultStep.label = "dt = tau/100 (the default)";
    defaultStep.slope = 0, defaultStep.intercept = -2, defaultStep.x0 = low, defaultStep.x1 = high;
    defaultStep.color = plot::rgba(200, 30, 30);
    defaultStep.dashed = true;
    figure.lines.push_back(defaultStep);
    writeFigure(out, "stability_plow_speed", figure);
}

}  // namespace

SceneParams pyramidScene(TangentialModel model) {
    SceneParams scene = parseScene(pyramidSceneText(), "pyramid.toml (built in)").params;
    scene.material.tangentialModel = model;
    if (model == TangentialModel::spring) scene.name = "pyramid-spring";
    return scene;
}

int runAccuracy(const AccuracyOptions& options) {
    if (options.outDir.empty()) throw badInput("accuracy: give an output folder with -o OUT");
    if (!(options.scale > 0 && options.scale <= 1)) throw badInput("accuracy: --scale must be in (0, 1]");
    const std::filesystem::path out = options.outDir;
    checkOutputFolder(out, options.force);
    createOutputFolder(out, options.force);
    std::error_code ignored;
    std::filesystem::remove(out / "snapshots", ignored);  // a run folder's, empty here
    ProgressLine progress(!options.quiet);
    const auto started = std::chrono::steady_clock::now();
    const double cpuStarted = processCpuSeconds();
    const std::string loadAtStart = loadAverage();
    std::ostringstream preface;
    preface << "furrow accuracy" << (options.stability ? " --stability" : "") << (options.quick ? " --quick" : "")
            << (options.scale < 1 ? " (scale " + number(options.scale) + ")" : "") << "\n";

    if (options.stability) {
        std::optional<MoundStart> mound;
        if (options.scale >= 0.5 || !options.quick) mound = prepareMound(options.quick, options.scale, out, progress);
        const auto rows = stabilityMap(options.quick, options.scale, mound ? &*mound : nullptr, progress);
        std::ostringstream csv, text;
        csv << "method,precision,case,measured_critical_dt_over_tau,analytic_critical_dt_over_tau\n";
        text << preface.str()
             << "critical dt/tau by bisection (blow-up: the guard fires, a collision gains more than 1 % energy, a resting\n"
                "contact's oscillation doubles, or the plow's ledger opens by more than 5 % of the work); the analytic\n"
                "column is the linear limit of the integrator's step for that pair (velocity Verlet and symplectic Euler:\n"
                "omega0 dt < 2 (sqrt(1 + zeta^2) - zeta)), for the plow the scene's own limit (furrow info); each integrator\n"
                "with the pair kernel in double and in float (the linear limit is the same for both; the flat wall's law\n"
                "is double in either precision)\n\n";
        for (const auto& r : rows) {
            csv << integratorName(r.method.integrator) << "," << precisionName(r.method.precision) << ",\"" << r.caseName << "\"," << number(r.measured) << ","
                << (r.analytic > 0 ? number(r.analytic) : "") << "\n";
            char line[200];
            std::snprintf(line, sizeof line, "  %-17s %-6s %-50s measured %-9s linear %s\n", integratorName(r.method.integrator),
                          precisionName(r.method.precision),
                          r.caseName.c_str(), number(r.measured).c_str(), r.analytic > 0 ? number(r.analytic).c_str() : "-");
            text << line;
        }
        writeText(out / "stability.csv", csv.str());
        writeStabilityPng(out / "stability.png", rows);
        // Failure modes, each with a figure (and its data beside it).
        std::string failures;
        plowSpeedFigure(out, rows, failures);
        verletLimitFigure(out, 0.5 * (1 - GrainParams{}.polydispersity), failures);
        symplecticEulerFigure(out, options.scale, failures);
        creepFigure(out, failures);
        text << "\nfailure modes (failure_*.png, stability_plow_speed.png; the data in the .csv beside each):\n" << failures;
        writeText(out / "stability.txt", text.str());
        progress.finish();
        std::fputs(text.str().c_str(), stdout);
        return exitcode::success;
    }

    std::vector<Row> rows;
    const auto collisionGrid = settingsGrid(options.quick, false);
    const auto fullGrid = settingsGrid(options.quick, true);
    size_t done = 0;
    const size_t total = collisionGrid.size() * 4 + fullGrid.size();
    auto show = [&](const std::string& what, const Setting& setting) {
        checkInterrupt(options.stopRequested, "accuracy");
        if (progress.due())
            progress.show("accuracy: " + std::to_string(done) + "/" + std::to_string(total) + " " + what + " " + setting.label());
        ++done;
    };
    for (const Setting& setting : collisionGrid) {
        show("two_disk_collision", setting);
        collisionProblem(setting, rows);
    }
    for (const Setting& setting : collisionGrid) {
        show("sliding_disk", setting);
        slidingDiskProblem(setting, options.scale, rows);
    }
    for (const Setting& setting : collisionGrid) {
        show("elastic_gas", setting);
        elasticGasProblem(setting, options.scale, rows);
    }
    for (const Setting& setting : collisionGrid) {
        show("resting_column", setting);
        restingColumnProblem(setting, rows);
    }
    // The plow: one mound state, one reference per tangential model (velocity Verlet, dt = tau/400).
    const MoundStart mound = prepareMound(options.quick, options.scale, out, progress);
    std::map<TangentialModel, PlowWindow> reference;
    for (TangentialModel model : {TangentialModel::regularizedCoulomb, TangentialModel::spring}) {
        if (progress.due(true)) progress.show(std::string("accuracy: plow reference (dt = tau/400, ") + tangentialName(model) + ")");
        SceneParams scene = mound.scene;
        Setting{Integrator::velocityVerlet, 0.0025, model, 0.15}.applyTo(scene);
        World world(scene);
        world.restoreState(mound.state);
        Cost cost;
        reference[model] = plowWindow(world, mound.window, cost);
    }
    for (const Setting& setting : fullGrid) {
        show("plow", setting);
        plowProblem(setting, mound, reference, rows);
    }
    progress.finish();

    const std::vector<std::pair<std::string, std::string>> metrics = {
        {"two_disk_collision", "restitution"}, {"two_disk_collision", "contact_time"}, {"sliding_disk", "final_speed"},
        {"sliding_disk", "frictional_dissipation"}, {"elastic_gas", "energy_drift"}, {"resting_column", "overlap"}, {"plow", "drag"},
        {"plow", "lift"}, {"plow", "plowed_mass"}};
    writeText(out / "pareto.csv", paretoCsv(rows));
    for (const auto& [problem, metric] : metrics) {
        const bool main = problem == "plow" && metric == "drag";
        writeParetoPng(out / (main ? std::string("pareto.png") : "pareto_" + problem + "_" + metric + ".png"), rows, problem, metric);
    }
    preface << "plow: " << mound.scene.grains.count << " grains, L = " << mound.scene.domain.length << " d, v = "
            << mound.scene.plow.speed << ", window " << mound.window << " time units from OUT/mound.state; reference "
            << "velocity_verlet at dt = tau/400 per tangential model; 'within noise' = error below twice the block error\n"
            << "wall time of this invocation: "
            << duration(std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count()) << " (CPU "
            << duration(processCpuSeconds() - cpuStarted) << "); load average (1 min) " << loadAtStart << " at the start, "
            << loadAverage() << " at the end\n"
            << "cost: CPU seconds of this process per unit of simulated time (one thread; the chart's axis and the\n"
            << "speed-ups below); the wall-clock columns of pareto.csv include the time other programs held the core\n";
    const std::string summary = summaryText(rows, metrics, preface.str());
    writeText(out / "summary.txt", summary);
    std::fputs(summary.c_str(), stdout);
    return exitcode::success;
}

}  // namespace furrow
