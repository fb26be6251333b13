// furrow — run outputs: time-series columns, VTK snapshots, atomic writes.
#include "outputs.h"

#include "vtk_xml.h"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <sstream>
#include <stdexcept>

#include <fcntl.h>
#include <unistd.h>

namespace furrow {

const std::vector<TimeseriesColumn>& timeseriesColumns() {
    static const std::vector<TimeseriesColumn> columns = {
        {"time", [](const Observables& o) { return o.time; }},
        {"step", [](const Observables& o) { return static_cast<double>(o.step); }},
        {"plow_tip_x", [](const Observables& o) { return o.plowTipX; }},
        {"plow_tip_y", [](const Observables& o) { return o.plowTipY; }},
        {"at_depth", [](const Observables& o) { return o.plowAtDepth ? 1.0 : 0.0; }},
        {"lift_force", [](const Observables& o) { return o.liftForce; }},
        {"drag_force", [](const Observables& o) { return o.dragForce; }},
        {"plowed_mass_geometric", [](const Observables& o) { return o.plowedMassGeometric; }},
        {"plowed_mass_area", [](const Observables& o) { return o.plowedMassArea; }},
        {"plowed_mass_momentum", [](const Observables& o) { return o.plowedMassMomentum; }},
        {"contact_length", [](const Observables& o) { return o.contactLength; }},
        {"avalanche_angle", [](const Observables& o) { return o.avalancheAngle; }},
        {"mound_toe_distance", [](const Observables& o) { return o.moundToeDistance; }},
        {"plowed_surface_height", [](const Observables& o) { return o.plowedSurfaceHeight; }},
        {"translational_kinetic", [](const Observables& o) { return o.translationalKinetic; }},
        {"rotational_kinetic", [](const Observables& o) { return o.rotationalKinetic; }},
        {"gravitational", [](const Observables& o) { return o.gravitational; }},
        {"elastic", [](const Observables& o) { return o.elastic; }},
        {"total_energy", [](const Observables& o) { return o.totalEnergy(); }},
        {"injected_power", [](const Observables& o) { return o.injectedPower; }},
        {"collisional_power", [](const Observables& o) { return o.collisionalPower; }},
        {"frictional_power", [](const Observables& o) { return o.frictionalPower; }},
        {"injected_work", [](const Observables& o) { return o.injectedWork; }},
        {"collisional_dissipation", [](const Observables& o) { return o.collisionalDissipation; }},
        {"frictional_dissipation", [](const Observables& o) { return o.frictionalDissipation; }},
        {"energy_residual", [](const Observables& o) { return o.energyResidual; }},
        {"contact_count", [](const Observables& o) { return static_cast<double>(o.contactCount); }},
        {"max_overlap_fraction", [](const Observables& o) { return o.maxOverlapFraction; }},
        {"sleep_dissipation", [](const Observables& o) { return o.sleepDissipation; }},
        {"awake_fraction", [](const Observables& o) { return o.awakeFraction; }},
        {"blade_velocity_y", [](const Observables& o) { return o.bladeVelocityY; }},
        {"blade_kinetic", [](const Observables& o) { return o.bladeKinetic; }},
        {"blade_potential", [](const Observables& o) { return o.bladePotential; }},
        {"blade_damping_dissipation", [](const Observables& o) { return o.bladeDampingDissipation; }},
    };
    return columns;
}

std::string timeseriesHeader() {
    std::string header;
    for (const auto& c : timeseriesColumns()) {
        if (!header.empty()) header += ',';
        header.append(c.name);
    }
    return header;
}

std::string timeseriesRow(const Observables& o) {
    std::string row;
    char buffer[40];
    for (const auto& c : timeseriesColumns()) {
        std::snprintf(buffer, sizeof buffer, "%.17g", c.value(o));
        if (!row.empty()) row += ',';
        row += buffer;
    }
    return row;
}

void writeFileAtomic(const std::string& path, const std::string& content) {
    const std::string partial = path + ".partial";
    const int fd = ::open(partial.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    if (fd < 0) throw std::runtime_error("cannot write " + partial + ": " + std::strerror(errno));
    size_t written = 0;
    while (written < content.size()) {
        const ssize_t n = ::write(fd, content.data() + written, content.size() - written);
        if (n < 0) {
            if (errno == EINTR) continue;
            const std::string reason = std::strerror(errno);
            ::close(fd);
            throw std::runtime_error("failed writing " + partial + ": " + reason);
        }
        written += static_cast<size_t>(n);
    }
    ::fsync(fd);
    ::close(fd);
    if (std::rename(partial.c_str(), path.c_str()) != 0)
        throw std::runtime_error("cannot rename " + partial + " to " + path + ": " + std::strerror(errno));
}

std::string vtpText(const State& state, double length, std::span<const std::int32_t> counts) {
    const int bodies = state.bodyCount();
    if (counts.size() != static_cast<size_t>(bodies)) throw std::invalid_argument("vtpText: one contact count per body");
    // Grains in id order, then floor grains, then plow disks.
    std::vector<int> order(static_cast<size_t>(bodies));
    for (int i = 0; i < state.grainCount; ++i) {
        const int id = state.grainId[i];
        order[(id >= 0 && id < state.grainCount) ? id : i] = i;
    }
    for (int b = state.grainCount; b < bodies; ++b) order[b] = b;
    const auto n = static_cast<size_t>(bodies);
    // The arrays, binary (appended raw, io/vtk_xml.h): the doubles exactly, 76 bytes a body.
    std::vector<double> radius(n), velocity(3 * n, 0.0), spin(n), points(3 * n, 0.0);
    std::vector<std::int32_t> contacts(n), id(n), kind(n);
    std::vector<std::int32_t> connectivity(n), offsets(n);  // bodies < 2^31 (kMaxStateBodies)
    for (size_t k = 0; k < n; ++k) {
        const int b = order[k];
        radius[k] = state.radius[b];
        velocity[3 * k] = state.vx[b], velocity[3 * k + 1] = state.vy[b];
        spin[k] = state.spin[b];
        contacts[k] = counts[b];
        id[k] = b < state.grainCount ? state.grainId[b] : -1;
        kind[k] = b < state.grainCount ? 0 : b < state.firstPlowDisk() ? 1 : 2;
        points[3 * k] = state.x[b] - length * std::floor(state.x[b] / length);
        points[3 * k + 1] = state.y[b];
        connectivity[k] = static_cast<std::int32_t>(k);
        offsets[k] = static_cast<std::int32_t>(k) + 1;
    }
    VtkAppendedArrays arrays;
    std::ostringstream out;
    out.precision(17);
    out << "<?xml version=\"1.0\"?>\n"
        << vtkFileTag("PolyData")
        << "  <PolyData>\n"
        // The dataset's field data (VTK reads it here, under <PolyData>, not inside a piece).
        << "    <FieldData>\n"
        << "      <DataArray type=\"Float64\" Name=\"TIME\" NumberOfTuples=\"1\" format=\"ascii\">" << state.time
        << "</DataArray>\n"
        << "    </FieldData>\n"
        << "    <Piece NumberOfPoints=\"" << bodies << "\" NumberOfVerts=\"" << bodies
        << "\" NumberOfLines=\"0\" NumberOfStrips=\"0\" NumberOfPolys=\"0\">\n"
        << "      <PointData Scalars=\"radius\" Vectors=\"velocity\">\n"
        << "        " << arrays.array("radius", radius)
        << "        " << arrays.array("velocity", velocity, 3)
        << "        " << arrays.array("spin", spin)
        << "        " << arrays.array("contact_count", contacts)
        << "        " << arrays.array("id", id)
        << "        " << arrays.array("kind", kind)
        << "      </PointData>\n"
        << "      <Points>\n"
        << "        " << arrays.array("Points", points, 3)
        << "      </Points>\n"
        << "      <Verts>\n"
        << "        " << arrays.array("connectivity", connectivity)
        << "        " << arrays.array("offsets", offsets)
        << "      </Verts>\n"
        << "    </Piece>\n"
        << "  </PolyData>\n"
        << arrays.appendedData()
        << "</VTKFile>\n";
    return out.str();
}

}  // namespace furrow
