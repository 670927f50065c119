// The vocabulary tree and the inverted-file database (places/): words
// recovered from constructed clusters (binary and float), centres and
// TF-IDF weights by hand, eq. 45 and the L1 score on hand vectors, the
// database's scores equal to the direct ones, the file's round trip and its
// refusal of foreign, corrupt, cut and mismatched files.

#include <catch2/catch.hpp>
#include <cmath>
#include <fstream>
#include <map>
#include <random>
#include <set>

#include "core/error.h"
#include "places/bow_database.h"
#include "places/vocabulary.h"
#include "tests/tests_support.h"

namespace firebot::places {
namespace {

VocabularyInfo binary_info(int cols = 32) {
  VocabularyInfo info;
  info.descriptor_type = "brief";
  info.descriptor_cols = cols;
  info.descriptor_cv_type = CV_8U;
  info.norm = DescriptorNorm::Hamming;
  info.pipeline_name = "TEST-BRIEF";
  info.pipeline_hash = "fnv1a64:0";
  return info;
}

VocabularyInfo float_info(int cols = 16) {
  VocabularyInfo info;
  info.descriptor_type = "surf";
  info.descriptor_cols = cols;
  info.descriptor_cv_type = CV_32F;
  info.norm = DescriptorNorm::L2;
  info.pipeline_name = "TEST-SURF";
  info.pipeline_hash = "fnv1a64:1";
  return info;
}

// `clusters` random binary centres; each image holds `per_image` noisy copies
// of every centre (3 of 256 bits flipped), so cluster c's rows sit at rows
// c * per_image .. of each image.
std::vector<cv::Mat> binary_clusters(int clusters, int images, int per_image, std::mt19937& rng, cv::Mat& centres) {
  centres.create(clusters, 32, CV_8U);
  cv::randu(centres, 0, 256);
  std::vector<cv::Mat> out;
  for (int i = 0; i < images; ++i) {
    cv::Mat m(clusters * per_image, 32, CV_8U);
    for (int c = 0; c < clusters; ++c)
      for (int k = 0; k < per_image; ++k) {
        cv::Mat row = m.row(c * per_image + k);
        centres.row(c).copyTo(row);
        for (int f = 0; f < 3; ++f) {
          const int bit = static_cast<int>(rng() % 256);
          row.at<std::uint8_t>(bit / 8) ^= static_cast<std::uint8_t>(1 << (bit % 8));
        }
      }
    out.push_back(m);
  }
  return out;
}

TEST_CASE("binary clusters become one word each") {
  std::mt19937 rng(7);
  cv::theRNG().state = 7;
  cv::Mat centres;
  const auto images = binary_clusters(10, 5, 4, rng, centres);
  VocabularyParams params;
  params.branching = 10;
  params.levels = 1;
  const Vocabulary v = Vocabulary::train(images, binary_info(), params);
  REQUIRE(v.words() == 10);
  std::set<WordId> words;
  for (int c = 0; c < 10; ++c) {
    const WordId w = v.word(images[0], c * 4);
    words.insert(w);
    for (const cv::Mat& image : images)
      for (int k = 0; k < 4; ++k) CHECK(v.word(image, c * 4 + k) == w);
    // The majority centre of noisy copies is the true centre.
    CHECK(cv::norm(v.centre(v.ancestor(w, 0)), centres.row(c), cv::NORM_HAMMING) == 0);
  }
  CHECK(words.size() == 10);
}

TEST_CASE("float clusters: no word mixes two clusters") {
  // 20 tight clusters, k = 20: k-means++ seeds one centre in each (a row of
  // a seeded cluster has a near-zero chance of being drawn again), and the
  // second level splits each cluster's noise into words of its own.
  std::mt19937 rng(3);
  cv::theRNG().state = 3;
  std::normal_distribution<float> noise(0, 0.02f);
  std::vector<cv::Mat> images;
  cv::Mat centres(20, 16, CV_32F);
  cv::randn(centres, 0, 1);
  for (int i = 0; i < 4; ++i) {
    cv::Mat m(20 * 3, 16, CV_32F);
    for (int r = 0; r < m.rows; ++r)
      for (int c = 0; c < 16; ++c) m.at<float>(r, c) = centres.at<float>(r / 3, c) + noise(rng);
    images.push_back(m);
  }
  VocabularyParams params;
  params.branching = 20;
  params.levels = 2;
  const Vocabulary v = Vocabulary::train(images, float_info(), params);
  CHECK(v.words() > 20);
  std::map<WordId, int> cluster_of;
  for (const cv::Mat& image : images)
    for (int r = 0; r < image.rows; ++r) {
      const auto [it, inserted] = cluster_of.emplace(v.word(image, r), r / 3);
      CHECK(it->second == r / 3);
    }
  for (WordId w = 0; w < v.words(); ++w) CHECK(v.depth(v.ancestor(w, 0)) <= 2);
}

TEST_CASE("cluster centres by hand: bitwise majority and mean") {
  // Bits, most significant first: 11110000, 11000000, 11110011 -> bits 7..4
  // are set in at least two rows, bits 1 and 0 in one: 11110000.
  cv::Mat binary = (cv::Mat_<std::uint8_t>(3, 1) << 0xF0, 0xC0, 0xF3);
  CHECK(cluster_centre(binary, {0, 1, 2}, DescriptorNorm::Hamming).at<std::uint8_t>(0) == 0xF0);
  // Two of four rows set bit 7: a tie stays unset.
  cv::Mat tie = (cv::Mat_<std::uint8_t>(4, 1) << 0x80, 0x80, 0x00, 0x00);
  CHECK(cluster_centre(tie, {0, 1, 2, 3}, DescriptorNorm::Hamming).at<std::uint8_t>(0) == 0x00);
  cv::Mat floats = (cv::Mat_<float>(3, 2) << 1, 2, 3, 4, 5, 9);
  const cv::Mat mean = cluster_centre(floats, {0, 2}, DescriptorNorm::L2);
  CHECK(mean.at<float>(0) == Approx(3.0));
  CHECK(mean.at<float>(1) == Approx(5.5));
}

TEST_CASE("TF-IDF weights by hand") {
  // Three distinct rows A, B, C (far apart) in three images:
  //   image 0: A A B   image 1: B C   image 2: C
  // n_A = 1, n_B = 2, n_C = 2 of N = 3 images -> idf_A = ln 3, idf_B = idf_C = ln 1.5.
  cv::Mat a(1, 32, CV_8U, cv::Scalar(0x00)), b(1, 32, CV_8U, cv::Scalar(0xFF)), c(1, 32, CV_8U, cv::Scalar(0x0F));
  cv::Mat i0, i1, i2 = c.clone();
  cv::vconcat(std::vector<cv::Mat>{a, a, b}, i0);
  cv::vconcat(std::vector<cv::Mat>{b, c}, i1);
  VocabularyParams params;
  params.branching = 3;
  params.levels = 1;
  const Vocabulary v = Vocabulary::train({i0, i1, i2}, binary_info(), params);
  REQUIRE(v.words() == 3);
  const WordId wa = v.word(a, 0), wb = v.word(b, 0), wc = v.word(c, 0);
  CHECK(v.word_weight(wa) == Approx(std::log(3.0)));
  CHECK(v.word_weight(wb) == Approx(std::log(1.5)));
  CHECK(v.word_weight(wc) == Approx(std::log(1.5)));
  // Image 0's vector: A twice, B once, then unit L2 length.
  const BowVector bow = v.transform(i0);
  REQUIRE(bow.size() == 2);
  const double xa = 2 * std::log(3.0), xb = std::log(1.5), n = std::hypot(xa, xb);
  for (const auto& [w, x] : bow) CHECK(x == Approx(w == wa ? xa / n : xb / n));
  // The direct index at the words' level groups the features by word.
  FeatureVector direct;
  v.transform(i0, direct, 0);
  CHECK(direct.at(v.ancestor(wa, 0)) == std::vector<int>{0, 1});
  CHECK(direct.at(v.ancestor(wb, 0)) == std::vector<int>{2});
}

TEST_CASE("eq. 45 and the L1 score on hand vectors") {
  const BowVector a{{1, 1.0}, {2, 1.0}}, b{{1, 1.0}}, c{{3, 2.0}};
  CHECK(score_l2(a, a) == Approx(1.0));
  CHECK(score_l2(a, c) == 0.0);
  // dot = 1/sqrt(2) -> 1 - sqrt(1 - 0.70711) = 0.45880.
  CHECK(score_l2(a, b) == Approx(1.0 - std::sqrt(1.0 - 1.0 / std::sqrt(2.0))).epsilon(1e-12));
  CHECK(score_l2(a, b) == Approx(0.45880).margin(1e-5));
  CHECK(score_l1(a, a) == Approx(1.0));
  CHECK(score_l1(a, c) == 0.0);
  // L1-unit: a = (0.5, 0.5), b = (1): 0.5 * (0.5 + 1 - 0.5) = 0.5.
  CHECK(score_l1(a, b) == Approx(0.5));
  CHECK(score_l2({}, a) == 0.0);
}

Vocabulary random_vocabulary(Scoring scoring, std::vector<cv::Mat>& images) {
  cv::theRNG().state = 11;
  for (int i = 0; i < 30; ++i) {
    cv::Mat m(200, 32, CV_8U);
    cv::randu(m, 0, 256);
    images.push_back(m);
  }
  VocabularyParams params;
  params.branching = 5;
  params.levels = 3;
  params.scoring = scoring;
  return Vocabulary::train(images, binary_info(), params);
}

TEST_CASE("the database's scores and ranking equal the direct scores") {
  for (const Scoring scoring : {Scoring::L2, Scoring::L1}) {
    std::vector<cv::Mat> images;
    const Vocabulary v = random_vocabulary(scoring, images);
    BowDatabase db(v);
    std::vector<BowVector> vectors;
    for (const cv::Mat& m : images) vectors.push_back(v.transform(m));
    for (const auto& bow : vectors) db.add(bow);
    const auto results = db.query(vectors[3], 0);
    REQUIRE(!results.empty());
    CHECK(results.front().entry == 3);
    CHECK(results.front().score == Approx(1.0));
    for (std::size_t i = 1; i < results.size(); ++i) {
      CHECK(results[i].score == Approx(v.score(vectors[3], vectors[results[i].entry])).margin(1e-12));
      CHECK(results[i - 1].score >= results[i].score);
    }
    // Filter and erase leave the entries out.
    const auto filtered = db.query(vectors[3], 5, 0, [](EntryId e) { return e != 3; });
    CHECK(filtered.size() == 5);
    for (const auto& r : filtered) CHECK(r.entry != 3);
    db.erase(3);
    for (const auto& r : db.query(vectors[3], 0)) CHECK(r.entry != 3);
  }
}

TEST_CASE("vocabulary file: round trip, and refusal of foreign, corrupt and cut files") {
  std::vector<cv::Mat> images;
  const Vocabulary v = random_vocabulary(Scoring::L2, images);
  testing::TempDir dir;
  const auto file = dir.path() / "v.fbvoc";
  v.save(file);
  const Vocabulary w = Vocabulary::load(file);
  CHECK(w.words() == v.words());
  CHECK(w.nodes() == v.nodes());
  CHECK(w.info().pipeline_name == "TEST-BRIEF");
  CHECK(w.info().training_images == 30);
  for (int r = 0; r < images[0].rows; ++r) CHECK(w.word(images[0], r) == v.word(images[0], r));
  const BowVector a = v.transform(images[1]), b = w.transform(images[1]);
  CHECK(a == b);

  std::ifstream in(file, std::ios::binary);
  const std::string bytes((std::istreambuf_iterator<char>(in)), {});
  auto write = [&](const std::string& name, const std::string& content) {
    const auto p = dir.path() / name;
    std::ofstream(p, std::ios::binary) << content;
    return p;
  };
  CHECK_THROWS_AS(Vocabulary::load(dir.path() / "missing.fbvoc"), DataError);
  CHECK_THROWS_WITH(Vocabulary::load(write("foreign", "P6\n640 512\n255\n" + std::string(100, 'x'))),
                    Catch::Contains("foreign") && Catch::Contains("not a firebot vocabulary"));
  std::string flipped = bytes;
  flipped[bytes.size() / 2] ^= 0x40;
  CHECK_THROWS_WITH(Vocabulary::load(write("flipped", flipped)), Catch::Contains("checksum"));
  for (const std::size_t cut : {std::size_t{4}, std::size_t{20}, bytes.size() / 3, bytes.size() - 1})
    CHECK_THROWS_AS(Vocabulary::load(write("cut", bytes.substr(0, cut))), DataError);
}

TEST_CASE("a vocabulary of another descriptor is refused, naming both") {
  std::vector<cv::Mat> images;
  const Vocabulary v = random_vocabulary(Scoring::L2, images);
  CHECK_THROWS_WITH(v.check_compatible("SURF-SURF", "h", "surf", 64, CV_32F, DescriptorNorm::L2, "slam.json"),
                    Catch::Contains("'brief'") && Catch::Contains("'surf'") && Catch::Contains("slam.json"));
  std::string warning;
  v.check_compatible("ORB-BRIEF", "h", "brief", 32, CV_8U, DescriptorNorm::Hamming, "x", &warning);
  CHECK_THAT(warning, Catch::Contains("TEST-BRIEF"));
  cv::Mat wrong(3, 64, CV_32F, cv::Scalar(1));
  CHECK_THROWS_AS(v.transform(wrong), ConfigError);
}

TEST_CASE("training refuses too little data and bad parameters") {
  VocabularyParams params;
  cv::Mat few(3, 32, CV_8U, cv::Scalar(1));
  CHECK_THROWS_AS(Vocabulary::train({few}, binary_info(), params), DataError);
  params.branching = 1;
  CHECK_THROWS_AS(Vocabulary::train({few}, binary_info(), params), ConfigError);
}

}  // namespace
}  // namespace firebot::places
