//! Products with a constant symmetric matrix that is much sparser than its skyline profile
//! (the consistent mass matrix of a linkage fills about 40 % of its envelope): the nonzero
//! entries of the upper triangle as a coordinate list, so a product costs one multiply-add
//! per stored nonzero and none for the zeros inside the profile.

use super::skyline::SkylineMatrix;

/// The nonzero entries of a symmetric matrix: the diagonal and the strict upper triangle.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct SymmetricSparse {
    diagonal: Vec<f64>,
    /// (row, column, value) with row < column, column by column.
    upper: Vec<(u32, u32, f64)>,
}

impl SymmetricSparse {
    /// The nonzero entries of an assembled (not factorized) skyline matrix.
    ///
    /// # Panics
    /// If `matrix` is factorized or its dimension exceeds `u32::MAX`.
    pub fn from_skyline(matrix: &SkylineMatrix) -> Self {
        assert!(
            !matrix.is_factored(),
            "a factorized matrix has no entries to copy"
        );
        let n = matrix.dimension();
        let index = |i: usize| u32::try_from(i).expect("dimension larger than 2^32");
        let pattern = matrix.pattern();
        let values = matrix.values();
        let mut diagonal = vec![0.0; n];
        let mut upper = Vec::new();
        for (col, d) in diagonal.iter_mut().enumerate() {
            let range = pattern.column_range(col);
            let first = pattern.first_row(col);
            let column = &values[range];
            *d = column[column.len() - 1];
            for (k, &value) in column[..column.len() - 1].iter().enumerate() {
                if value != 0.0 {
                    upper.push((index(first + k), index(col), value));
                }
            }
        }
        Self { diagonal, upper }
    }

    /// Number of rows and columns.
    pub fn dimension(&self) -> usize {
        self.diagonal.len()
    }

    /// Number of stored nonzeros of the strict upper triangle.
    pub fn upper_nonzeros(&self) -> usize {
        self.upper.len()
    }

    /// y = self * x
    ///
    /// # Panics
    /// If the slice lengths differ from the dimension.
    pub fn mul_vec(&self, x: &[f64], y: &mut [f64]) {
        let n = self.dimension();
        assert_eq!(x.len(), n, "x has the wrong length");
        assert_eq!(y.len(), n, "y has the wrong length");
        for ((yi, d), xi) in y.iter_mut().zip(&self.diagonal).zip(x) {
            *yi = d * xi;
        }
        for &(row, col, value) in &self.upper {
            let (r, c) = (row as usize, col as usize);
            y[r] += value * x[c];
            y[c] += value * x[r];
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fem::skyline::SkylinePattern;

    /// The same products as the skyline matrix it was taken from, for a profile with zeros
    /// inside it and a dof coupled to nothing.
    #[test]
    fn products_equal_those_of_the_skyline_matrix() {
        let groups: [&[usize]; 3] = [&[0, 2, 5], &[1, 3], &[3, 4, 5]];
        let mut matrix = SkylineMatrix::new(SkylinePattern::from_groups(7, groups));
        let entries = [
            (0, 0, 4.0),
            (0, 2, -1.0),
            (2, 5, 0.5),
            (1, 1, 3.0),
            (1, 3, 0.25),
            (3, 4, -2.0),
            (4, 5, 1.5),
            (2, 2, 5.0),
            (3, 3, 6.0),
            (4, 4, 7.0),
            (5, 5, 8.0),
            (6, 6, 2.0),
        ];
        for &(r, c, v) in &entries {
            matrix.add(r, c, v).unwrap();
        }
        let sparse = SymmetricSparse::from_skyline(&matrix);
        assert_eq!(sparse.dimension(), 7);
        // Five off-diagonal nonzeros; the profile stores more entries than that.
        assert_eq!(sparse.upper_nonzeros(), 5);
        assert!(matrix.pattern().stored_entries() > 7 + 5);
        let x: Vec<f64> = (0..7).map(|i| (0.9 * i as f64).cos()).collect();
        let (mut expected, mut got) = (vec![0.0; 7], vec![0.0; 7]);
        matrix.mul_vec(&x, &mut expected);
        sparse.mul_vec(&x, &mut got);
        for (e, g) in expected.iter().zip(&got) {
            assert!(
                (e - g).abs() <= 1e-15 * e.abs().max(1.0),
                "{expected:?} vs {got:?}"
            );
        }
    }
}
