#pragma once
// A thin RAII layer over the HDF5 C API: files, groups, double/int datasets (row-major on disk, as HDF5
// and statismo expect; 32-bit variants for statismo files), string attributes and datasets. Every failure
// throws partface::Error naming the file and path.
#include <Eigen/Core>
#include <string>
#include <vector>

namespace partface::io::h5 {

using RowMatrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

class File {
 public:
  static File create(const std::string& path);  // truncates
  static File open_read(const std::string& path);
  ~File();
  File(File&&) noexcept;
  File(const File&) = delete;
  File& operator=(const File&) = delete;

  const std::string& path() const { return path_; }
  bool exists(const std::string& object) const;  // "/a/b/c"
  void create_group(const std::string& group);   // creates parents as needed

  void write_matrix(const std::string& name, const Eigen::MatrixXd& M);  // rows x cols
  void write_vector(const std::string& name, const Eigen::VectorXd& v);
  void write_ints(const std::string& name, const std::vector<int>& v);
  void write_int_matrix(const std::string& name, const Eigen::Matrix<int, Eigen::Dynamic, Eigen::Dynamic>& M);
  void write_scalar(const std::string& name, double v);
  void write_int(const std::string& name, int v);
  void write_string_attr(const std::string& object, const std::string& attr, const std::string& value);
  // Stored as 32-bit floats / unsigned ints, as statismo writes its files (values converted on write).
  void write_matrix_f32(const std::string& name, const Eigen::MatrixXd& M);
  void write_vector_f32(const std::string& name, const Eigen::VectorXd& v);
  void write_scalar_f32(const std::string& name, double v);
  void write_uint_matrix(const std::string& name,
                         const Eigen::Matrix<int, Eigen::Dynamic, Eigen::Dynamic>& M);
  // A scalar fixed-length string dataset (NUL-terminated), statismo's form for strings.
  void write_string(const std::string& name, const std::string& value);

  // The first max_cols columns only when max_cols >= 0 (a model's selected eigenvectors).
  Eigen::MatrixXd read_matrix(const std::string& name, Eigen::Index max_cols = -1) const;
  Eigen::VectorXd read_vector(const std::string& name) const;
  std::vector<int> read_ints(const std::string& name) const;
  Eigen::Matrix<int, Eigen::Dynamic, Eigen::Dynamic> read_int_matrix(const std::string& name) const;
  double read_scalar(const std::string& name) const;
  int read_int(const std::string& name) const;
  std::string read_string_attr(const std::string& object, const std::string& attr) const;
  bool has_attr(const std::string& object, const std::string& attr) const;  // false when either is missing
  std::string read_string(const std::string& name) const;                   // a scalar string dataset
  // A dataset's dimensions as stored (row-major order), without reading it.
  std::vector<std::size_t> shape(const std::string& name) const;
  // The stored element type of a dataset: "float32", "float64", "int32", "uint32", "string", or "other".
  std::string stored_type(const std::string& name) const;

 private:
  File(long long id, std::string path) : id_(id), path_(std::move(path)) {}
  long long id_ = -1;
  std::string path_;
};

}  // namespace partface::io::h5
