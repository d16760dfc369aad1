// Steps an ancf-shell scene through the FMI 2.0 Co-Simulation API of the installed library
// (linked directly: no dlopen) and prints the tip's z coordinate after every step.
//
//   ancf_shell_example UNPACKED_FMU_DIR [STEPS]
//
// UNPACKED_FMU_DIR is an FMU made by `ancf-shell package` and unpacked (`unzip iso_plate.fmu
// -d iso_plate`): the program reads the GUID, the value reference of `tip.z` and the step size
// from its modelDescription.xml and hands the library the scene in its resources/ folder.
// Output: one line "step time tip.z" per communication step (17 significant digits).
#include <ancf_shell.h>

#include <cctype>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <string>

namespace {

/// What the program needs from modelDescription.xml.
struct Description {
    std::string guid;
    fmi2ValueReference tip_z = 0;
    fmi2Real step_size = 0.0;
};

/// The whole file `path` (throws when it cannot be read).
std::string read_file(const std::string &path) {
    std::ifstream in(path, std::ios::binary);
    if (!in) throw std::runtime_error("cannot read " + path);
    std::ostringstream s;
    s << in.rdbuf();
    return s.str();
}

/// The value of attribute `name` of the first element at or after `from` that has it.
std::string attribute(const std::string &xml, std::size_t from, const std::string &name) {
    const std::string key = " " + name + "=\"";
    const std::size_t start = xml.find(key, from);
    if (start == std::string::npos) throw std::runtime_error("no attribute " + name);
    const std::size_t begin = start + key.size();
    return xml.substr(begin, xml.find('"', begin) - begin);
}

/// GUID, the value reference of `tip.z` and the default step size of an unpacked FMU.
Description describe(const std::string &dir) {
    const std::string xml = read_file(dir + "/modelDescription.xml");
    Description d;
    d.guid = attribute(xml, 0, "guid");
    const std::size_t tip = xml.find("name=\"tip.z\"");
    if (tip == std::string::npos) throw std::runtime_error("the FMU has no output tip.z");
    d.tip_z = static_cast<fmi2ValueReference>(std::stoul(attribute(xml, tip, "valueReference")));
    d.step_size = std::stod(attribute(xml, xml.find("<DefaultExperiment"), "stepSize"));
    return d;
}

/// `file://` URI of the resources folder (absolute path, reserved bytes percent-encoded).
std::string resource_uri(const std::string &dir) {
    char *absolute = realpath((dir + "/resources").c_str(), nullptr);
    if (absolute == nullptr) throw std::runtime_error("no resources folder in " + dir);
    std::string uri = "file://";
    for (const char *p = absolute; *p != '\0'; ++p) {
        const unsigned char c = static_cast<unsigned char>(*p);
        const bool plain = std::isalnum(c) || c == '/' || c == '-' || c == '_' || c == '.' || c == '~';
        char escaped[4];
        std::snprintf(escaped, sizeof escaped, "%%%02X", c);
        uri += plain ? std::string(1, *p) : std::string(escaped);
    }
    std::free(absolute);
    return uri;
}

/// The master's logger: the message is a printf format without arguments ("%%" for "%").
void logger(fmi2ComponentEnvironment, fmi2String instance, fmi2Status status, fmi2String category,
            fmi2String message, ...) {
    std::fprintf(stderr, "[%s] %s (status %d): %s\n", category, instance, static_cast<int>(status), message);
}

/// Throws when an FMI call did not return fmi2OK.
void check(fmi2Status status, const char *call) {
    if (status != fmi2OK) throw std::runtime_error(std::string(call) + " failed");
}

/// Instantiates the FMU of `dir` and leaves Initialization Mode.
fmi2Component start(const std::string &dir, const Description &d, const fmi2CallbackFunctions *callbacks) {
    const std::string uri = resource_uri(dir);
    fmi2Component c = fmi2Instantiate("example", fmi2CoSimulation, d.guid.c_str(), uri.c_str(), callbacks,
                                      fmi2False, fmi2False);
    if (c == nullptr) throw std::runtime_error("fmi2Instantiate failed");
    check(fmi2SetupExperiment(c, fmi2False, 0.0, 0.0, fmi2False, 0.0), "fmi2SetupExperiment");
    check(fmi2EnterInitializationMode(c), "fmi2EnterInitializationMode");
    check(fmi2ExitInitializationMode(c), "fmi2ExitInitializationMode");
    return c;
}

/// `steps` communication steps on the grid k h (as fmpy steps), printing tip.z after each.
void simulate(fmi2Component c, const Description &d, int steps) {
    const fmi2Real h = d.step_size;
    for (int k = 0; k < steps; ++k) {
        const fmi2Real tc = k * h;
        const fmi2Real next = (k + 1) * h;
        check(fmi2DoStep(c, tc, next - tc, fmi2True), "fmi2DoStep");
        fmi2Real z = 0.0;
        check(fmi2GetReal(c, &d.tip_z, 1, &z), "fmi2GetReal");
        std::printf("%d %.17g %.17g\n", k + 1, next, z);
    }
}

}  // namespace

int main(int argc, char **argv) {
    if (argc < 2 || argc > 3) {
        std::fprintf(stderr, "usage: %s UNPACKED_FMU_DIR [STEPS]\n", argv[0]);
        return 2;
    }
    try {
        const std::string dir = argv[1];
        const int steps = argc == 3 ? std::stoi(argv[2]) : 5;
        const Description d = describe(dir);
        const fmi2CallbackFunctions callbacks = {logger, nullptr, nullptr, nullptr, nullptr};
        fmi2Component c = start(dir, d, &callbacks);
        simulate(c, d, steps);
        check(fmi2Terminate(c), "fmi2Terminate");
        fmi2FreeInstance(c);
    } catch (const std::exception &e) {
        std::fprintf(stderr, "ancf_shell_example: %s\n", e.what());
        return 1;
    }
    return 0;
}
