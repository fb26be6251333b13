#include <gtest/gtest.h>
#include "furrow/contact_law.h"
TEST(ContactLaw, EtaForRestitution) {
    const double eta = furrow::etaForRestitution(1e4, 0.8);
    EXPECT_NEAR(furrow::analyzeCollision(1e4, eta, 0.5).restitution, 0.8, 1e-9);
}
