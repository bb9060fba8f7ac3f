#include "partface/io/hdf5.hpp"

#include <hdf5.h>

#include <filesystem>

#include "partface/base/error.hpp"

namespace partface::io::h5 {
namespace {

// HDF5 prints its own error stack by default; we report errors ourselves.
struct Quiet {
  Quiet() { H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr); }
};
const Quiet quiet_once;

struct Handle {
  Handle(hid_t i, herr_t (*c)(hid_t)) : id(i), close(c) {}
  Handle(Handle&& o) noexcept : id(o.id), close(o.close) { o.id = -1; }
  Handle(const Handle&) = delete;
  Handle& operator=(const Handle&) = delete;
  Handle& operator=(Handle&&) = delete;
  hid_t id;
  herr_t (*close)(hid_t);
  ~Handle() {
    if (id >= 0) close(id);
  }
};

[[noreturn]] void fail(const std::string& file, const std::string& what) {
  throw file_error(file, what);
}

std::vector<hsize_t> dims_of(hid_t dset) {
  Handle space{H5Dget_space(dset), H5Sclose};
  const int rank = H5Sget_simple_extent_ndims(space.id);
  std::vector<hsize_t> d(static_cast<std::size_t>(std::max(rank, 0)));
  if (rank > 0) H5Sget_simple_extent_dims(space.id, d.data(), nullptr);
  return d;
}

}  // namespace

File File::create(const std::string& path) {
  const hid_t id = H5Fcreate(path.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT);
  if (id < 0) fail(path, "cannot create HDF5 file");
  return File(id, path);
}

File File::open_read(const std::string& path) {
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) fail(path, "file not found");
  if (H5Fis_hdf5(path.c_str()) <= 0) fail(path, "not an HDF5 file (truncated or corrupt?)");
  const hid_t id = H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  if (id < 0) fail(path, "cannot open HDF5 file (truncated or corrupt?)");
  return File(id, path);
}

File::~File() {
  if (id_ >= 0) H5Fclose(id_);
}

File::File(File&& o) noexcept : id_(o.id_), path_(std::move(o.path_)) {
  o.id_ = -1;
}

bool File::exists(const std::string& object) const {
  // Check each prefix: H5Lexists fails on a missing intermediate group.
  std::string prefix;
  std::size_t pos = 1;
  while (pos <= object.size()) {
    const std::size_t next = object.find('/', pos);
    prefix = object.substr(0, next);
    if (H5Lexists(id_, prefix.c_str(), H5P_DEFAULT) <= 0) return false;
    if (next == std::string::npos) break;
    pos = next + 1;
  }
  return true;
}

void File::create_group(const std::string& group) {
  std::size_t pos = 1;
  while (true) {
    const std::size_t next = group.find('/', pos);
    const std::string prefix = group.substr(0, next);
    if (H5Lexists(id_, prefix.c_str(), H5P_DEFAULT) <= 0) {
      Handle g{H5Gcreate2(id_, prefix.c_str(), H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT), H5Gclose};
      if (g.id < 0) fail(path_, "cannot create group " + prefix);
    }
    if (next == std::string::npos) break;
    pos = next + 1;
  }
}

namespace {

// `type` is the memory type of `data`; `stored` the file's (the same when negative).
void write_raw(hid_t file, const std::string& path, const std::string& name, hid_t type,
               const std::vector<hsize_t>& dims, const void* data, hid_t stored = -1) {
  Handle space{dims.empty() ? H5Screate(H5S_SCALAR)
                            : H5Screate_simple(static_cast<int>(dims.size()), dims.data(), nullptr),
               H5Sclose};
  Handle dset{H5Dcreate2(file, name.c_str(), stored < 0 ? type : stored, space.id, H5P_DEFAULT, H5P_DEFAULT,
                         H5P_DEFAULT),
              H5Dclose};
  if (dset.id < 0) fail(path, "cannot create dataset " + name);
  if (H5Dwrite(dset.id, type, H5S_ALL, H5S_ALL, H5P_DEFAULT, data) < 0)
    fail(path, "cannot write dataset " + name);
}

// An open dataset whose stored form has been checked (type, size against the file, layout).
struct Checked {
  Handle dset;
  std::vector<hsize_t> dims;
  hsize_t count = 0;
};

Checked open_checked(hid_t file, const std::string& path, const std::string& name, hid_t type) {
  Handle dset{H5Dopen2(file, name.c_str(), H5P_DEFAULT), H5Dclose};
  if (dset.id < 0) fail(path, "missing dataset " + name);
  std::vector<hsize_t> dims = dims_of(dset.id);
  // The stored type must be what we write (IEEE doubles, 32/64-bit integers): a corrupt type could make
  // HDF5 allocate a conversion buffer of any size.
  Handle stored{H5Dget_type(dset.id), H5Tclose};
  const H5T_class_t cls = stored.id < 0 ? H5T_NO_CLASS : H5Tget_class(stored.id);
  const std::size_t bytes = stored.id < 0 ? 0 : H5Tget_size(stored.id);
  const H5T_class_t want = H5Tget_class(type);
  if (cls != want || bytes == 0 || bytes > 8)
    fail(path, "dataset " + name + " does not hold " + (want == H5T_FLOAT ? "floating-point" : "integer") +
                   " values of at most 8 bytes");
  // A corrupt header can claim any size: our files are never compressed, so a dataset's stored values
  // (float32 ones take 4 bytes each) cannot take more bytes than the file has (checked before allocating,
  // without overflow).
  std::error_code ec;
  const auto file_bytes = static_cast<hsize_t>(std::filesystem::file_size(path, ec));
  const hsize_t limit = ec ? (hsize_t{1} << 40) : file_bytes / bytes + 1;
  hsize_t count = 1;
  for (auto d : dims) {
    if (d != 0 && count > limit / d)
      fail(path, "dataset " + name + " claims more values than the file holds");
    count *= d;
  }
  if (count > limit) fail(path, "dataset " + name + " claims more values than the file holds");
  // Our writer stores every dataset contiguously and whole; anything else is a damaged or foreign file (and
  // libhdf5 1.10 trusts a compact layout's stated size when it copies).
  Handle create{H5Dget_create_plist(dset.id), H5Pclose};
  if (create.id < 0 || H5Pget_layout(create.id) != H5D_CONTIGUOUS ||
      (count > 0 && H5Dget_storage_size(dset.id) != count * bytes))
    fail(path, "dataset " + name + " is not stored as PartFace writes it (damaged file?)");
  return {std::move(dset), std::move(dims), count};
}

template <typename T>
std::vector<T> read_raw(hid_t file, const std::string& path, const std::string& name, hid_t type,
                        std::vector<hsize_t>& dims) {
  Checked c = open_checked(file, path, name, type);
  dims = c.dims;
  std::vector<T> data(c.count);
  if (c.count > 0 && H5Dread(c.dset.id, type, H5S_ALL, H5S_ALL, H5P_DEFAULT, data.data()) < 0) {
    fail(path, "cannot read dataset " + name + " (corrupt file?)");
  }
  return data;
}

}  // namespace

void File::write_matrix(const std::string& name, const Eigen::MatrixXd& M) {
  const hsize_t dims[2] = {static_cast<hsize_t>(M.rows()), static_cast<hsize_t>(M.cols())};
  if (M.size() == 0) {
    write_raw(id_, path_, name, H5T_NATIVE_DOUBLE, {dims[0], dims[1]}, nullptr);
    return;
  }
  Handle space{H5Screate_simple(2, dims, nullptr), H5Sclose};
  Handle dset{
      H5Dcreate2(id_, name.c_str(), H5T_NATIVE_DOUBLE, space.id, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT),
      H5Dclose};
  if (dset.id < 0) fail(path_, "cannot create dataset " + name);
  // Blocks of rows (about 8 MB) turned row-major one at a time: no second whole copy of a large basis.
  const Eigen::Index cols = M.cols(), block = std::max<Eigen::Index>(1, (Eigen::Index{1} << 20) / cols);
  RowMatrix buffer(std::min(block, M.rows()), cols);
  for (Eigen::Index r0 = 0; r0 < M.rows(); r0 += block) {
    const Eigen::Index nr = std::min(block, M.rows() - r0);
    buffer.topRows(nr) = M.middleRows(r0, nr);
    const hsize_t start[2] = {static_cast<hsize_t>(r0), 0},
                  count[2] = {static_cast<hsize_t>(nr), static_cast<hsize_t>(cols)};
    Handle mem_space{H5Screate_simple(2, count, nullptr), H5Sclose};
    if (mem_space.id < 0 ||
        H5Sselect_hyperslab(space.id, H5S_SELECT_SET, start, nullptr, count, nullptr) < 0 ||
        H5Dwrite(dset.id, H5T_NATIVE_DOUBLE, mem_space.id, space.id, H5P_DEFAULT, buffer.data()) < 0)
      fail(path_, "cannot write dataset " + name);
  }
}

void File::write_vector(const std::string& name, const Eigen::VectorXd& v) {
  write_raw(id_, path_, name, H5T_NATIVE_DOUBLE, {static_cast<hsize_t>(v.size())}, v.data());
}

void File::write_ints(const std::string& name, const std::vector<int>& v) {
  write_raw(id_, path_, name, H5T_NATIVE_INT, {static_cast<hsize_t>(v.size())}, v.data());
}

void File::write_int_matrix(const std::string& name,
                            const Eigen::Matrix<int, Eigen::Dynamic, Eigen::Dynamic>& M) {
  const Eigen::Matrix<int, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> R = M;
  write_raw(id_, path_, name, H5T_NATIVE_INT,
            {static_cast<hsize_t>(M.rows()), static_cast<hsize_t>(M.cols())}, R.data());
}

void File::write_scalar(const std::string& name, double v) {
  write_raw(id_, path_, name, H5T_NATIVE_DOUBLE, {}, &v);
}
void File::write_int(const std::string& name, int v) {
  write_raw(id_, path_, name, H5T_NATIVE_INT, {}, &v);
}

void File::write_string_attr(const std::string& object, const std::string& attr, const std::string& value) {
  Handle obj{H5Oopen(id_, object.c_str(), H5P_DEFAULT), H5Oclose};
  if (obj.id < 0) fail(path_, "cannot open " + object);
  Handle type{H5Tcopy(H5T_C_S1), H5Tclose};
  H5Tset_size(type.id, std::max<std::size_t>(1, value.size()));
  Handle space{H5Screate(H5S_SCALAR), H5Sclose};
  Handle a{H5Acreate2(obj.id, attr.c_str(), type.id, space.id, H5P_DEFAULT, H5P_DEFAULT), H5Aclose};
  if (a.id < 0 || H5Awrite(a.id, type.id, value.empty() ? "" : value.c_str()) < 0) {
    fail(path_, "cannot write attribute " + object + "@" + attr);
  }
}

void File::write_matrix_f32(const std::string& name, const Eigen::MatrixXd& M) {
  const RowMatrix R = M;
  write_raw(id_, path_, name, H5T_NATIVE_DOUBLE,
            {static_cast<hsize_t>(M.rows()), static_cast<hsize_t>(M.cols())}, R.data(), H5T_IEEE_F32LE);
}

void File::write_vector_f32(const std::string& name, const Eigen::VectorXd& v) {
  write_raw(id_, path_, name, H5T_NATIVE_DOUBLE, {static_cast<hsize_t>(v.size())}, v.data(), H5T_IEEE_F32LE);
}

void File::write_scalar_f32(const std::string& name, double v) {
  write_raw(id_, path_, name, H5T_NATIVE_DOUBLE, {}, &v, H5T_IEEE_F32LE);
}

void File::write_uint_matrix(const std::string& name,
                             const Eigen::Matrix<int, Eigen::Dynamic, Eigen::Dynamic>& M) {
  if (M.size() > 0 && M.minCoeff() < 0)
    fail(path_, "dataset " + name + ": negative value for unsigned storage");
  const Eigen::Matrix<int, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> R = M;
  write_raw(id_, path_, name, H5T_NATIVE_INT,
            {static_cast<hsize_t>(M.rows()), static_cast<hsize_t>(M.cols())}, R.data(), H5T_STD_U32LE);
}

void File::write_string(const std::string& name, const std::string& value) {
  Handle type{H5Tcopy(H5T_C_S1), H5Tclose};
  H5Tset_size(type.id, value.size() + 1);  // + the terminating NUL
  H5Tset_strpad(type.id, H5T_STR_NULLTERM);
  Handle space{H5Screate(H5S_SCALAR), H5Sclose};
  Handle dset{H5Dcreate2(id_, name.c_str(), type.id, space.id, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT),
              H5Dclose};
  if (dset.id < 0 || H5Dwrite(dset.id, type.id, H5S_ALL, H5S_ALL, H5P_DEFAULT, value.c_str()) < 0)
    fail(path_, "cannot write dataset " + name);
}

std::string File::read_string(const std::string& name) const {
  Handle dset{H5Dopen2(id_, name.c_str(), H5P_DEFAULT), H5Dclose};
  if (dset.id < 0) fail(path_, "missing dataset " + name);
  Handle type{H5Dget_type(dset.id), H5Tclose};
  if (H5Tget_class(type.id) != H5T_STRING || H5Tis_variable_str(type.id) > 0)
    fail(path_, "dataset " + name + " is not a fixed-length string");
  const std::size_t size = H5Tget_size(type.id);
  if (size == 0 || size > (1u << 20)) fail(path_, "dataset " + name + " has an implausible string size");
  std::string value(size, '\0');
  Handle mem{H5Tcopy(H5T_C_S1), H5Tclose};
  H5Tset_size(mem.id, size);
  if (H5Dread(dset.id, mem.id, H5S_ALL, H5S_ALL, H5P_DEFAULT, value.data()) < 0)
    fail(path_, "cannot read dataset " + name);
  while (!value.empty() && value.back() == '\0') value.pop_back();
  return value;
}

std::vector<std::size_t> File::shape(const std::string& name) const {
  Handle dset{H5Dopen2(id_, name.c_str(), H5P_DEFAULT), H5Dclose};
  if (dset.id < 0) fail(path_, "missing dataset " + name);
  const auto dims = dims_of(dset.id);
  return {dims.begin(), dims.end()};
}

std::string File::stored_type(const std::string& name) const {
  Handle dset{H5Dopen2(id_, name.c_str(), H5P_DEFAULT), H5Dclose};
  if (dset.id < 0) fail(path_, "missing dataset " + name);
  Handle type{H5Dget_type(dset.id), H5Tclose};
  const std::size_t bytes = H5Tget_size(type.id);
  switch (H5Tget_class(type.id)) {
    case H5T_FLOAT:
      return bytes == 4 ? "float32" : bytes == 8 ? "float64" : "other";
    case H5T_INTEGER:
      if (bytes != 4) return "other";
      return H5Tget_sign(type.id) == H5T_SGN_NONE ? "uint32" : "int32";
    case H5T_STRING:
      return "string";
    default:
      return "other";
  }
}

Eigen::MatrixXd File::read_matrix(const std::string& name, Eigen::Index max_cols) const {
  const Checked c = open_checked(id_, path_, name, H5T_NATIVE_DOUBLE);
  if (c.dims.size() != 2) fail(path_, "dataset " + name + " is not a matrix");
  const auto rows = static_cast<Eigen::Index>(c.dims[0]), stored_cols = static_cast<Eigen::Index>(c.dims[1]);
  const Eigen::Index cols = max_cols < 0 ? stored_cols : std::min(max_cols, stored_cols);
  Eigen::MatrixXd M(rows, cols);
  if (rows == 0 || cols == 0) return M;
  // Blocks of rows (about 8 MB): the row-major file turned column-major without a second whole copy, and
  // only the first `cols` columns read.
  const Eigen::Index block = std::max<Eigen::Index>(1, (Eigen::Index{1} << 20) / cols);
  Handle file_space{H5Dget_space(c.dset.id), H5Sclose};
  RowMatrix buffer(std::min(block, rows), cols);
  for (Eigen::Index r0 = 0; r0 < rows; r0 += block) {
    const Eigen::Index nr = std::min(block, rows - r0);
    const hsize_t start[2] = {static_cast<hsize_t>(r0), 0},
                  count[2] = {static_cast<hsize_t>(nr), static_cast<hsize_t>(cols)};
    Handle mem_space{H5Screate_simple(2, count, nullptr), H5Sclose};
    if (file_space.id < 0 || mem_space.id < 0 ||
        H5Sselect_hyperslab(file_space.id, H5S_SELECT_SET, start, nullptr, count, nullptr) < 0 ||
        H5Dread(c.dset.id, H5T_NATIVE_DOUBLE, mem_space.id, file_space.id, H5P_DEFAULT, buffer.data()) < 0)
      fail(path_, "cannot read dataset " + name + " (corrupt file?)");
    M.middleRows(r0, nr) = buffer.topRows(nr);
  }
  return M;
}

Eigen::VectorXd File::read_vector(const std::string& name) const {
  std::vector<hsize_t> dims;
  const auto data = read_raw<double>(id_, path_, name, H5T_NATIVE_DOUBLE, dims);
  if (dims.size() != 1) fail(path_, "dataset " + name + " is not a vector");
  return Eigen::Map<const Eigen::VectorXd>(data.data(), static_cast<Eigen::Index>(data.size()));
}

std::vector<int> File::read_ints(const std::string& name) const {
  std::vector<hsize_t> dims;
  auto data = read_raw<int>(id_, path_, name, H5T_NATIVE_INT, dims);
  if (dims.size() != 1) fail(path_, "dataset " + name + " is not a vector");
  return data;
}

Eigen::Matrix<int, Eigen::Dynamic, Eigen::Dynamic> File::read_int_matrix(const std::string& name) const {
  std::vector<hsize_t> dims;
  const auto data = read_raw<int>(id_, path_, name, H5T_NATIVE_INT, dims);
  if (dims.size() != 2) fail(path_, "dataset " + name + " is not a matrix");
  return Eigen::Map<const Eigen::Matrix<int, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(
      data.data(), static_cast<Eigen::Index>(dims[0]), static_cast<Eigen::Index>(dims[1]));
}

double File::read_scalar(const std::string& name) const {
  std::vector<hsize_t> dims;
  const auto data = read_raw<double>(id_, path_, name, H5T_NATIVE_DOUBLE, dims);
  if (data.size() != 1) fail(path_, "dataset " + name + " is not a scalar");
  return data[0];
}

int File::read_int(const std::string& name) const {
  std::vector<hsize_t> dims;
  const auto data = read_raw<int>(id_, path_, name, H5T_NATIVE_INT, dims);
  if (data.size() != 1) fail(path_, "dataset " + name + " is not a scalar");
  return data[0];
}

bool File::has_attr(const std::string& object, const std::string& attr) const {
  if (!exists(object)) return false;
  Handle obj{H5Oopen(id_, object.c_str(), H5P_DEFAULT), H5Oclose};
  return obj.id >= 0 && H5Aexists(obj.id, attr.c_str()) > 0;
}

std::string File::read_string_attr(const std::string& object, const std::string& attr) const {
  Handle obj{H5Oopen(id_, object.c_str(), H5P_DEFAULT), H5Oclose};
  if (obj.id < 0) fail(path_, "missing " + object);
  if (H5Aexists(obj.id, attr.c_str()) <= 0) fail(path_, "missing attribute " + object + "@" + attr);
  Handle a{H5Aopen(obj.id, attr.c_str(), H5P_DEFAULT), H5Aclose};
  Handle type{H5Aget_type(a.id), H5Tclose};
  if (H5Tget_class(type.id) != H5T_STRING)
    fail(path_, "attribute " + object + "@" + attr + " is not a string");
  if (H5Tis_variable_str(type.id) > 0) {  // as other tools (statismo) may write them
    char* buf = nullptr;
    Handle mem{H5Tcopy(H5T_C_S1), H5Tclose};
    H5Tset_size(mem.id, H5T_VARIABLE);
    if (H5Aread(a.id, mem.id, &buf) < 0 || !buf) fail(path_, "cannot read attribute " + object + "@" + attr);
    std::string value(buf);
    H5free_memory(buf);
    return value;
  }
  const std::size_t size = H5Tget_size(type.id);
  std::string value(size, '\0');
  Handle mem{H5Tcopy(H5T_C_S1), H5Tclose};
  H5Tset_size(mem.id, size);
  if (H5Aread(a.id, mem.id, value.data()) < 0) fail(path_, "cannot read attribute " + object + "@" + attr);
  while (!value.empty() && value.back() == '\0') value.pop_back();
  return value;
}

}  // namespace partface::io::h5
