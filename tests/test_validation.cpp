// furrow tests — scene validation: out-of-range parameters throw ParameterError naming the field by its
// C++ member (the scene file's key names are io's: see SceneFile.EngineErrorsNameTheKey).
#include <gtest/gtest.h>

#include <functional>
#include <string>

#include "test_support.h"

namespace furrow {
namespace {

struct BadScene {
    const char* name;
    const char* field;  ///< expected in the message
    std::function<void(SceneParams&)> spoil;
};

class InvalidScene : public ::testing::TestWithParam<BadScene> {};

TEST_P(InvalidScene, ValidateAndConstructorThrow) {
    const BadScene& bad = GetParam();
    SceneParams scene;
    ASSERT_NO_THROW(validateScene(scene)) << "the default scene must be valid";
    bad.spoil(scene);
    try {
        validateScene(scene);
        ADD_FAILURE() << "validateScene accepted " << bad.name;
    } catch (const ParameterError& error) {
        EXPECT_NE(std::string(error.what()).find(bad.field), std::string::npos) << error.what();
    }
    EXPECT_THROW(World{scene}, ParameterError);
    EXPECT_THROW(makeModel(scene), ParameterError);
}

INSTANTIATE_TEST_SUITE_P(
    Fields, InvalidScene,
    ::testing::Values(
        BadScene{"NegativeStiffness", "material.stiffness", [](SceneParams& s) { s.material.stiffness = -1e4; }},
        BadScene{"ZeroStiffness", "material.stiffness", [](SceneParams& s) { s.material.stiffness = 0.0; }},
        BadScene{"NegativeFriction", "material.friction", [](SceneParams& s) { s.material.friction = -0.1; }},
        BadScene{"ZeroAngle", "plow.angleOfAttack", [](SceneParams& s) { s.plow.angleOfAttack = 0.0; }},
        BadScene{"StraightAngle", "plow.angleOfAttack", [](SceneParams& s) { s.plow.angleOfAttack = 180.0; }},
        BadScene{"NegativeAngle", "plow.angleOfAttack", [](SceneParams& s) { s.plow.angleOfAttack = -30.0; }},
        BadScene{"ZeroGrains", "grains.count", [](SceneParams& s) { s.grains.count = 0; }},
        BadScene{"PolydispersityOne", "grains.polydispersity", [](SceneParams& s) { s.grains.polydispersity = 1.0; }},
        BadScene{"PolydispersityAboveOne", "grains.polydispersity",
                 [](SceneParams& s) { s.grains.polydispersity = 1.5; }},
        BadScene{"BothEtaAndRestitution", "eta",
                 [](SceneParams& s) {
                     s.material.eta = 7.085;
                     s.material.restitution = 0.8;
                 }},
        BadScene{"RestitutionAboveOne", "material.restitution", [](SceneParams& s) { s.material.restitution = 1.2; }},
        BadScene{"NegativeEta", "material.eta", [](SceneParams& s) { s.material.eta = -1.0; }},
        BadScene{"ZeroTimeStep", "numerics.timeStepOverTau", [](SceneParams& s) { s.numerics.timeStepOverTau = 0.0; }},
        BadScene{"NaNFriction", "material.friction", [](SceneParams& s) { s.material.friction = std::nan(""); }}),
    [](const ::testing::TestParamInfo<BadScene>& param) { return std::string(param.param.name); });

// The boundaries themselves are valid: friction 0, polydispersity 0, restitution 1, a vertical blade.
TEST(SceneValidation, BoundaryValuesAreAccepted) {
    SceneParams scene;
    scene.material.friction = 0.0;
    scene.grains.polydispersity = 0.0;
    scene.material.restitution = 1.0;
    scene.plow.angleOfAttack = 90.0;
    EXPECT_NO_THROW(validateScene(scene));
    EXPECT_NO_THROW(World{scene});
    // A disabled plow is not checked: its angle does not matter.
    scene.plow.enabled = false;
    scene.plow.angleOfAttack = 0.0;
    EXPECT_NO_THROW(validateScene(scene));
}

// Explicit grains replace the count: count = 0 is fine with a list, overlapping grains are refused.
TEST(SceneValidation, ExplicitGrains) {
    SceneParams scene = testing::twoDiskScene();
    scene.grains.count = 0;
    scene.grains.explicitGrains = {ExplicitGrain{5.0, 5.0, 0.5}, ExplicitGrain{6.5, 5.0, 0.5}};
    EXPECT_NO_THROW(validateScene(scene));
    scene.grains.explicitGrains[1].x = 5.8;  // overlaps grain 0 by 0.2
    World world(scene);
    EXPECT_THROW(world.prepareBed(), ParameterError);
    scene.grains.explicitGrains[1].radius = 0.0;
    EXPECT_THROW(validateScene(scene), ParameterError);
}

}  // namespace
}  // namespace furrow
